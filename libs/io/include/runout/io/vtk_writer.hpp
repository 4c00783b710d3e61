#pragma once
/// \file
/// VTK XML output for ParaView.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "runout/core/particle_set.hpp"
#include "runout/core/triangle_mesh.hpp"
#include "runout/io/raster.hpp"

namespace runout::io {

/// A named per-vertex scalar array written with a mesh.
using PointScalars = std::pair<std::string, std::vector<double>>;

/// The coordinates a VTK file's points are in. `local`: world minus the scene's origin, which
/// goes into field data as origin_m; ParaView renders in single precision, where a UTM
/// northing of 5e6 m keeps steps of 0.5 m. `world`: the CRS's own coordinates (origin_m 0), to
/// overlay with other georeferenced data in ParaView. Points are stored in double either way.
enum class VtkFrame { local, world };

/// Writes a triangle mesh as VTK PolyData (`.vtp`, binary, zlib-compressed) in world
/// coordinates minus the origin, with the elevation, the vertex source and `extra` arrays.
/// \throws Error if VTK cannot write the file.
void write_vtp(const std::filesystem::path& path, const TriangleMesh& mesh, const std::vector<PointScalars>& extra = {},
               VtkFrame frame = VtkFrame::local);

/// Writes particles as VTK PolyData vertices (`.vtp`, binary, LZ4) with every per-particle
/// field: volume_m3, mass_kg, density_kg_m3, m0, material, stress_Pa (6 components, Voigt xx yy
/// zz xy yz zx), pore_pressure_Pa; positions minus the origin, `origin_m` in field data.
/// \throws Error if VTK cannot write the file.
void write_particles_vtp(const std::filesystem::path& path, const ParticleSet& particles, VtkFrame frame = VtkFrame::local);

/// Points with named per-point arrays: what a snapshot of the solver's particles is made of.
struct PointCloud {
  std::array<double, 3> origin{};               ///< world origin of the local frame, origin_m in field data
  double time_s = 0.0;                          ///< time_s in field data
  VtkFrame frame = VtkFrame::local;             ///< the coordinates written
  std::vector<std::array<double, 3>> position;  ///< local frame
  struct RealArray {
    std::string name;
    int components = 1;
    std::vector<double> values;  ///< components per point, point after point
  };
  std::vector<RealArray> reals;  ///< in file order
  std::vector<std::pair<std::string, std::vector<int>>> integers;  ///< after the real arrays
};

/// Writes `cloud` as a VTK unstructured grid of vertex cells (`.vtu`, binary, LZ4), so that
/// ParaView draws and filters the points as points.
/// \throws Error if an array has the wrong length or VTK cannot write the file.
void write_point_cloud_vtu(const std::filesystem::path& path, const PointCloud& cloud);

/// What post needs of a snapshot of the solver's particles (simulate writes them with
/// write_point_cloud_vtu: speed_m_s, density_kg_m3, id and one-component fields).
struct SolverSnapshot {
  double time_s = 0.0;
  std::array<double, 3> origin{};                 ///< origin_m of the file
  std::vector<std::array<double, 3>> position;    ///< local frame (add origin for world)
  std::vector<double> speed, density;             ///< [m/s], [kg/m^3]
  std::vector<std::uint32_t> id;                  ///< the particle's index in the fill's particle file
  /// Every other one-component point array (pressure, pore pressure, the model's derived
  /// quantities such as tan_psi), by name, in file order.
  std::vector<PointScalars> scalars;
};
/// Reads a snapshot back with VTK's own XML reader.
/// \throws InputDataError if the file is missing, unreadable or lacks a field.
SolverSnapshot read_solver_snapshot_vtu(const std::filesystem::path& path);

/// Writes rasters of one grid as VTK image data (`.vti`, zlib): one point per cell centre, in
/// the local frame (world minus `origin`, which goes into field data as origin_m) at z = 0;
/// ParaView's "Warp By Scalar" on an elevation field lifts it onto the terrain.
/// \throws Error if a field has the wrong length or VTK cannot write the file.
void write_image_data_vti(const std::filesystem::path& path, const GridGeometry& grid, const std::array<double, 3>& origin,
                          const std::vector<PointScalars>& fields, VtkFrame frame = VtkFrame::local);

/// One field of a `.vti` written by write_image_data_vti, on its grid in world coordinates.
struct ImageField {
  GridGeometry grid;
  std::vector<double> values;  ///< row 0 north, as GridGeometry
};
/// Reads field `name` back with VTK's own reader. \throws InputDataError if missing.
ImageField read_image_field_vti(const std::filesystem::path& path, const std::string& name);

/// One entry of a ParaView collection.
struct CollectionEntry {
  double time_s = 0.0;
  std::string file;  ///< relative to the collection file
};

/// Writes a ParaView collection (`.pvd`) listing time-stamped VTK XML files.
/// \throws Error if the file cannot be written.
void write_pvd(const std::filesystem::path& path, const std::vector<CollectionEntry>& entries);

/// Reads a collection written by write_pvd: its entries in file order, each file a plain name
/// in the collection's folder. \throws InputDataError naming the file: missing, not a
/// collection, a time that is not a number, a file that is not a plain name.
std::vector<CollectionEntry> read_pvd(const std::filesystem::path& path);

}  // namespace runout::io
