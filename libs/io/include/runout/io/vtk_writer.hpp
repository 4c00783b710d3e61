#pragma once
/// \file
/// VTK XML output for ParaView.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "runout/core/triangle_mesh.hpp"

namespace runout::io {

/// A named per-vertex scalar array written with a mesh.
using PointScalars = std::pair<std::string, std::vector<double>>;

/// Writes a triangle mesh as VTK PolyData (`.vtp`, binary, zlib-compressed) in world
/// coordinates minus the origin, with the elevation, the vertex source and `extra` arrays.
/// \throws Error if VTK cannot write the file.
void write_vtp(const std::filesystem::path& path, const TriangleMesh& mesh, const std::vector<PointScalars>& extra = {});

}  // namespace runout::io
