#pragma once
/// \file
/// The terrain file (HDF5) that the terrain stage writes and the solver loads; its schema is
/// docs/formats/terrain_h5.md.

#include <filesystem>
#include <string>

#include "runout/core/triangle_mesh.hpp"

namespace runout::io {

/// Schema version written to the `format_version` attribute.
inline constexpr int kTerrainFormatVersion = 1;

/// Writes `mesh` to an HDF5 file. \throws Error if HDF5 cannot write it.
void write_terrain_hdf5(const std::filesystem::path& path, const TriangleMesh& mesh, const std::string& created_by);

/// Reads and checks a terrain file (format tag and version, shapes, finite coordinates,
/// triangle indices in range). \throws InputDataError naming the file and the problem.
TriangleMesh read_terrain_hdf5(const std::filesystem::path& path);

}  // namespace runout::io
