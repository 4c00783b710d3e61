#pragma once
/// \file
/// The solver's state in files, in io's formats: checkpoints (every array of the state, raw,
/// so that a run restarted from one continues bit-identically with the same thread count)
/// and ParaView snapshots of the particles. io knows the formats; this is where the solver's
/// arrays get their names.

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "runout/sph/solver.hpp"

namespace runout::simulate {

/// 2: pore pressure and terrain counters; 3: density_limited; 4: basal_push and the terrain wall counts
inline constexpr int kCheckpointFormatVersion = 4;

/// Writes `state`, with `metadata` (text the caller needs to resume, e.g. its own JSON
/// bookkeeping) stored beside it. \throws Error if the file cannot be written.
void write_checkpoint(const std::filesystem::path& path, const sph::SolverState& state, const std::string& created_by,
                      const std::string& metadata = {});

/// Reads a checkpoint. \throws InputDataError naming the file: missing, another format or
/// version, arrays of different lengths.
/// \param[out] metadata if given, receives the text written with the state.
sph::SolverState read_checkpoint(const std::filesystem::path& path, std::string* metadata = nullptr);

/// Writes the solver's soil particles (or, with `walls`, its wall particles) as a `.vtu` of
/// vertex cells with every state field: velocity_m_s (3), speed_m_s, acceleration_m_s2 (3),
/// displacement_m (3; from `start_position`, indexed by particle id; omitted if empty),
/// mass_kg, volume_m3, density_kg_m3, pressure_Pa (-tr(sigma)/3, compression positive),
/// stress_Pa (6, Voigt xx yy zz xy yz zx, tension positive), strain_rate_1_s (6, the same
/// order: sym grad v), pore_pressure_Pa, material and id; `origin_m` and `time_s` in field
/// data. `extra` arrays hold one value per solver particle (indexed like `particles`), e.g.
/// the quantities a constitutive model derives; only the written particles' values are kept.
/// With `world_frame`, the points are in world coordinates and origin_m is 0 (the vtk_frame
/// option's "world"). \throws Error if the file cannot be written.
void write_solver_particles_vtu(const std::filesystem::path& path, const sph::Particles& particles, const std::array<double, 3>& origin,
                                double time_s, const std::vector<sph::Vec3>& start_position, bool walls = false,
                                const std::vector<std::pair<std::string, std::vector<double>>>& extra = {}, bool world_frame = false);

}  // namespace runout::simulate
