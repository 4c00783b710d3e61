#pragma once
/// \file
/// VTK XML output for ParaView.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "runout/core/particle_set.hpp"
#include "runout/core/triangle_mesh.hpp"

namespace runout::io {

/// A named per-vertex scalar array written with a mesh.
using PointScalars = std::pair<std::string, std::vector<double>>;

/// Writes a triangle mesh as VTK PolyData (`.vtp`, binary, zlib-compressed) in world
/// coordinates minus the origin, with the elevation, the vertex source and `extra` arrays.
/// \throws Error if VTK cannot write the file.
void write_vtp(const std::filesystem::path& path, const TriangleMesh& mesh, const std::vector<PointScalars>& extra = {});

/// Writes particles as VTK PolyData vertices (`.vtp`, binary, LZ4) with every per-particle
/// field: volume_m3, mass_kg, density_kg_m3, m0, material, stress_Pa (6 components, Voigt xx yy
/// zz xy yz zx), pore_pressure_Pa; positions minus the origin, `origin_m` in field data.
/// \throws Error if VTK cannot write the file.
void write_particles_vtp(const std::filesystem::path& path, const ParticleSet& particles);

}  // namespace runout::io
