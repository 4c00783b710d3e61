#pragma once
/// \file
/// Files of named arrays and attributes (HDF5), in the project's own types: the form of
/// simulate's checkpoints, whose arrays simulate names and fills. Rows of several columns are
/// stored as [rows, columns] datasets; one column as a one-dimensional dataset.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace runout::io {

/// Builds a file in memory and writes it out whole with finish(): nothing is on disk before.
class ArrayFileWriter {
 public:
  /// \param[in] format the file's tag ("runout-checkpoint"), checked by ArrayFileReader with
  /// `version`. \param[in] what names the kind of file in messages ("checkpoint").
  /// \throws Error if HDF5 cannot start the file.
  ArrayFileWriter(std::filesystem::path path, const std::string& format, int version, const std::string& created_by, std::string what);
  ~ArrayFileWriter();
  ArrayFileWriter(const ArrayFileWriter&) = delete;
  ArrayFileWriter& operator=(const ArrayFileWriter&) = delete;

  /// A text of any length: an attribute up to 32 KB, else a dataset of its bytes named
  /// NAME_text (HDF5's earliest format holds no attribute over 64 KB); the reader reads either.
  void text_attribute(const char* name, const std::string& value);
  void attribute(const char* name, const std::vector<double>& values);
  void attribute(const char* name, const std::vector<unsigned long long>& values);
  /// `rows` x `columns` doubles, row-major.
  void array(const char* name, const double* values, std::size_t rows, std::size_t columns);
  void array(const char* name, const std::uint32_t* values, std::size_t rows);
  void array(const char* name, const std::uint16_t* values, std::size_t rows);
  void array(const char* name, const std::uint8_t* values, std::size_t rows);
  /// Writes the file to its path with one checked write.
  /// \throws Error "WHAT 'PATH': cannot write it (REASON)"; nothing is left at the path.
  void finish();

 private:
  struct File;
  std::unique_ptr<File> file_;
};

/// Reads a file written by ArrayFileWriter.
class ArrayFileReader {
 public:
  /// \throws InputDataError naming the file: missing, not HDF5, another format or version.
  ArrayFileReader(const std::filesystem::path& path, const std::string& format, int version, std::string what);
  ~ArrayFileReader();
  ArrayFileReader(const ArrayFileReader&) = delete;
  ArrayFileReader& operator=(const ArrayFileReader&) = delete;

  bool has_attribute(const char* name) const;
  /// \throws InputDataError if missing, of another type or of another size than `count`.
  std::string text_attribute(const char* name) const;
  std::vector<double> real_attribute(const char* name, std::size_t count) const;
  std::vector<unsigned long long> count_attribute(const char* name, std::size_t count) const;
  /// The rows of `columns` doubles, row-major (rows = size / columns).
  /// \throws InputDataError if missing or of another shape.
  std::vector<double> reals(const char* name, std::size_t columns) const;
  std::vector<std::uint32_t> uint32s(const char* name) const;
  std::vector<std::uint16_t> uint16s(const char* name) const;
  std::vector<std::uint8_t> uint8s(const char* name) const;
  /// "WHAT 'PATH'", for messages.
  const std::string& where() const;

 private:
  struct File;
  std::unique_ptr<File> file_;
};

}  // namespace runout::io
