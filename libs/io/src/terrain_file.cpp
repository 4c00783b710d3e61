#include "runout/io/terrain_file.hpp"

#include <hdf5.h>

#include <cmath>
#include <vector>

#include "runout/core/error.hpp"

namespace runout::io {

namespace fs = std::filesystem;

namespace {

/// Closes an HDF5 handle with the right function when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*closer)(hid_t)) : id_(id), closer_(closer) {}
  ~Handle() {
    if (id_ >= 0) closer_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*closer_)(hid_t);
};

void check(herr_t status, const std::string& what) {
  if (status < 0) throw Error(what);
}

void write_dataset(hid_t file, const char* name, hid_t type, const std::vector<hsize_t>& dims, const void* data,
                   const std::string& where) {
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle dataset(H5Dcreate2(file, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) throw Error(where + ": cannot create dataset " + name);
  if (dims[0] > 0) check(H5Dwrite(dataset.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + ": cannot write " + name);
}

void write_string_attribute(hid_t object, const char* name, const std::string& value, const std::string& where) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.empty() ? 1 : value.size());
  H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attribute(H5Acreate2(object, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  check(H5Awrite(attribute.get(), type.get(), value.empty() ? "" : value.c_str()), where + ": cannot write attribute " + name);
}

void write_numeric_attribute(hid_t object, const char* name, hid_t type, hsize_t count, const void* data,
                             const std::string& where) {
  Handle space(H5Screate_simple(1, &count, nullptr), H5Sclose);
  Handle attribute(H5Acreate2(object, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  check(H5Awrite(attribute.get(), type, data), where + ": cannot write attribute " + name);
}

std::string read_string_attribute(hid_t object, const char* name, const std::string& where) {
  if (H5Aexists(object, name) <= 0) throw InputDataError(where + ": attribute '" + std::string(name) + "' missing");
  Handle attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attribute.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING) throw InputDataError(where + ": attribute '" + std::string(name) + "' is not a string");
  std::string value(H5Tget_size(type.get()), '\0');
  Handle memory_type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(memory_type.get(), value.size());
  check(H5Aread(attribute.get(), memory_type.get(), value.data()), where + ": cannot read attribute " + name);
  value.resize(value.find('\0') == std::string::npos ? value.size() : value.find('\0'));
  return value;
}

template <typename T>
std::vector<T> read_numeric_attribute(hid_t object, const char* name, hid_t memory_type, std::size_t count,
                                      const std::string& where) {
  if (H5Aexists(object, name) <= 0) throw InputDataError(where + ": attribute '" + std::string(name) + "' missing");
  Handle attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  Handle space(H5Aget_space(attribute.get()), H5Sclose);
  if (static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())) != count)
    throw InputDataError(where + ": attribute '" + std::string(name) + "' has the wrong size");
  std::vector<T> values(count);
  check(H5Aread(attribute.get(), memory_type, values.data()), where + ": cannot read attribute " + name);
  return values;
}

/// Reads a dataset of shape [rows, columns] (columns = 0: one-dimensional) into `values`.
template <typename T>
std::size_t read_dataset(hid_t file, const char* name, hid_t memory_type, std::size_t columns, std::vector<T>& values,
                         const std::string& where) {
  if (H5Lexists(file, name, H5P_DEFAULT) <= 0) throw InputDataError(where + ": dataset '" + std::string(name) + "' missing");
  Handle dataset(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(dataset.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  hsize_t dims[2] = {0, 0};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  const bool shape_ok = columns == 0 ? rank == 1 : (rank == 2 && dims[1] == columns);
  if (!shape_ok) throw InputDataError(where + ": dataset '" + std::string(name) + "' has the wrong shape");
  values.resize(dims[0] * (columns == 0 ? 1 : columns));
  if (dims[0] > 0)
    check(H5Dread(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
          where + ": cannot read dataset " + name);
  return dims[0];
}

}  // namespace

void write_terrain_hdf5(const fs::path& path, const TriangleMesh& mesh, const std::string& created_by) {
  const std::string where = "terrain file '" + path.string() + "'";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw Error(where + ": cannot create");
  write_string_attribute(file.get(), "format", "runout-terrain", where);
  const int version = kTerrainFormatVersion;
  write_numeric_attribute(file.get(), "format_version", H5T_NATIVE_INT, 1, &version, where);
  write_numeric_attribute(file.get(), "origin", H5T_NATIVE_DOUBLE, 3, mesh.origin.data(), where);
  write_string_attribute(file.get(), "crs_wkt", mesh.crs_wkt, where);
  write_string_attribute(file.get(), "created_by", created_by, where);
  write_dataset(file.get(), "vertices", H5T_NATIVE_DOUBLE, {mesh.vertices.size(), 3}, mesh.vertices.data(), where);
  write_dataset(file.get(), "triangles", H5T_NATIVE_UINT32, {mesh.triangles.size(), 3}, mesh.triangles.data(), where);
  std::vector<std::uint8_t> sources = mesh.vertex_source;
  sources.resize(mesh.vertices.size(), static_cast<std::uint8_t>(VertexSource::dem_cell));
  write_dataset(file.get(), "vertex_source", H5T_NATIVE_UINT8, {sources.size()}, sources.data(), where);
  check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), where + ": cannot flush");
}

TriangleMesh read_terrain_hdf5(const fs::path& path) {
  const std::string where = "terrain file '" + path.string() + "'";
  std::error_code code;
  if (!fs::exists(path, code)) throw InputDataError(where + ": file not found");
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputDataError(where + ": not an HDF5 file");
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.valid()) throw InputDataError(where + ": cannot open");
  if (read_string_attribute(file.get(), "format", where) != "runout-terrain")
    throw InputDataError(where + ": not a runout terrain file (format attribute)");
  const auto version = read_numeric_attribute<int>(file.get(), "format_version", H5T_NATIVE_INT, 1, where);
  if (version[0] != kTerrainFormatVersion)
    throw InputDataError(where + ": format_version " + std::to_string(version[0]) + " not supported (expected " +
                         std::to_string(kTerrainFormatVersion) + ")");
  TriangleMesh mesh;
  const auto origin = read_numeric_attribute<double>(file.get(), "origin", H5T_NATIVE_DOUBLE, 3, where);
  mesh.origin = {origin[0], origin[1], origin[2]};
  mesh.crs_wkt = read_string_attribute(file.get(), "crs_wkt", where);
  std::vector<double> coordinates;
  const std::size_t vertex_count = read_dataset(file.get(), "vertices", H5T_NATIVE_DOUBLE, 3, coordinates, where);
  std::vector<std::uint32_t> indices;
  const std::size_t triangle_count = read_dataset(file.get(), "triangles", H5T_NATIVE_UINT32, 3, indices, where);
  read_dataset(file.get(), "vertex_source", H5T_NATIVE_UINT8, 0, mesh.vertex_source, where);
  if (mesh.vertex_source.size() != vertex_count) throw InputDataError(where + ": vertex_source has the wrong length");
  mesh.vertices.resize(vertex_count);
  for (std::size_t i = 0; i < vertex_count; ++i) {
    for (int k = 0; k < 3; ++k) {
      mesh.vertices[i][k] = coordinates[3 * i + k];
      if (!std::isfinite(mesh.vertices[i][k])) throw InputDataError(where + ": vertex " + std::to_string(i) + " is not finite");
    }
  }
  mesh.triangles.resize(triangle_count);
  for (std::size_t t = 0; t < triangle_count; ++t) {
    for (int k = 0; k < 3; ++k) {
      mesh.triangles[t][k] = indices[3 * t + k];
      if (mesh.triangles[t][k] >= vertex_count)
        throw InputDataError(where + ": triangle " + std::to_string(t) + " refers to a missing vertex");
    }
  }
  return mesh;
}

}  // namespace runout::io
