#include "runout/io/array_file.hpp"

#include "hdf5_support.hpp"

namespace runout::io {

using namespace hdf5;

namespace {

/// HDF5's earliest file format, the one these files keep (the later ones checksum a superblock
/// that an in-memory image taken before closing does not match), holds an attribute in its
/// object's header, at most 64 KB. A longer text (a long run's state with its energy history)
/// goes into a dataset of bytes named after it.
constexpr std::size_t kLargestTextAttribute = 32768;
std::string text_dataset_name(const char* name) { return std::string(name) + "_text"; }

}  // namespace

struct ArrayFileWriter::File {
  File(std::filesystem::path file_path, std::string file_what)
      : path(std::move(file_path)), what(std::move(file_what)), where(what + " '" + path.string() + "'"), handle(create_file(path, where), H5Fclose) {}
  std::filesystem::path path;
  std::string what, where;
  Handle handle;
};

ArrayFileWriter::ArrayFileWriter(std::filesystem::path path, const std::string& format, int version, const std::string& created_by,
                                 std::string what)
    : file_(std::make_unique<File>(std::move(path), std::move(what))) {
  write_header(file_->handle.get(), format, version, created_by, file_->where);
}

ArrayFileWriter::~ArrayFileWriter() = default;

void ArrayFileWriter::text_attribute(const char* name, const std::string& value) {
  if (value.size() <= kLargestTextAttribute) {
    write_string_attribute(file_->handle.get(), name, value, file_->where);
    return;
  }
  write_dataset(file_->handle.get(), text_dataset_name(name).c_str(), H5T_NATIVE_UINT8, {value.size()}, value.data(), file_->where);
}

void ArrayFileWriter::attribute(const char* name, const std::vector<double>& values) {
  write_numeric_attribute(file_->handle.get(), name, H5T_NATIVE_DOUBLE, values.size(), values.data(), file_->where);
}

void ArrayFileWriter::attribute(const char* name, const std::vector<unsigned long long>& values) {
  write_numeric_attribute(file_->handle.get(), name, H5T_NATIVE_ULLONG, values.size(), values.data(), file_->where);
}

void ArrayFileWriter::array(const char* name, const double* values, std::size_t rows, std::size_t columns) {
  if (columns == 1) write_dataset(file_->handle.get(), name, H5T_NATIVE_DOUBLE, {rows}, values, file_->where);
  else write_dataset(file_->handle.get(), name, H5T_NATIVE_DOUBLE, {rows, columns}, values, file_->where);
}

void ArrayFileWriter::array(const char* name, const std::uint32_t* values, std::size_t rows) {
  write_dataset(file_->handle.get(), name, H5T_NATIVE_UINT32, {rows}, values, file_->where);
}

void ArrayFileWriter::array(const char* name, const std::uint16_t* values, std::size_t rows) {
  write_dataset(file_->handle.get(), name, H5T_NATIVE_UINT16, {rows}, values, file_->where);
}

void ArrayFileWriter::array(const char* name, const std::uint8_t* values, std::size_t rows) {
  write_dataset(file_->handle.get(), name, H5T_NATIVE_UINT8, {rows}, values, file_->where);
}

void ArrayFileWriter::finish() { finish_file(file_->handle, file_->path, file_->what); }

struct ArrayFileReader::File {
  File(const std::filesystem::path& path, const std::string& format, int version, const std::string& what)
      : where(what + " '" + path.string() + "'"), handle(open_checked(path, format, version, version, where), H5Fclose) {}
  std::string where;
  Handle handle;
};

ArrayFileReader::ArrayFileReader(const std::filesystem::path& path, const std::string& format, int version, std::string what)
    : file_(std::make_unique<File>(path, format, version, what)) {}

ArrayFileReader::~ArrayFileReader() = default;

const std::string& ArrayFileReader::where() const { return file_->where; }

bool ArrayFileReader::has_attribute(const char* name) const {
  return H5Aexists(file_->handle.get(), name) > 0 || H5Lexists(file_->handle.get(), text_dataset_name(name).c_str(), H5P_DEFAULT) > 0;
}

std::string ArrayFileReader::text_attribute(const char* name) const {
  const std::string dataset = text_dataset_name(name);
  if (H5Lexists(file_->handle.get(), dataset.c_str(), H5P_DEFAULT) <= 0) return read_string_attribute(file_->handle.get(), name, file_->where);
  std::vector<std::uint8_t> bytes;
  read_dataset(file_->handle.get(), dataset.c_str(), H5T_NATIVE_UINT8, 0, bytes, file_->where);
  return std::string(bytes.begin(), bytes.end());
}

std::vector<double> ArrayFileReader::real_attribute(const char* name, std::size_t count) const {
  return read_numeric_attribute<double>(file_->handle.get(), name, H5T_NATIVE_DOUBLE, count, file_->where);
}

std::vector<unsigned long long> ArrayFileReader::count_attribute(const char* name, std::size_t count) const {
  return read_numeric_attribute<unsigned long long>(file_->handle.get(), name, H5T_NATIVE_ULLONG, count, file_->where);
}

std::vector<double> ArrayFileReader::reals(const char* name, std::size_t columns) const {
  std::vector<double> values;
  read_dataset(file_->handle.get(), name, H5T_NATIVE_DOUBLE, columns == 1 ? 0 : columns, values, file_->where);
  return values;
}

std::vector<std::uint32_t> ArrayFileReader::uint32s(const char* name) const {
  std::vector<std::uint32_t> values;
  read_dataset(file_->handle.get(), name, H5T_NATIVE_UINT32, 0, values, file_->where);
  return values;
}

std::vector<std::uint16_t> ArrayFileReader::uint16s(const char* name) const {
  std::vector<std::uint16_t> values;
  read_dataset(file_->handle.get(), name, H5T_NATIVE_UINT16, 0, values, file_->where);
  return values;
}

std::vector<std::uint8_t> ArrayFileReader::uint8s(const char* name) const {
  std::vector<std::uint8_t> values;
  read_dataset(file_->handle.get(), name, H5T_NATIVE_UINT8, 0, values, file_->where);
  return values;
}

}  // namespace runout::io
