#pragma once
/// \file
/// Solver checkpoints in HDF5: every array of the solver state, written raw so that a run
/// restarted from the file continues bit-identically with the same thread count.

#include <filesystem>
#include <string>

#include "runout/sph/solver.hpp"

namespace runout::io {

/// 2: pore pressure and terrain counters; 3: density_limited; 4: basal_push and the terrain wall counts
inline constexpr int kCheckpointFormatVersion = 4;

/// Writes `state`, with `metadata` (text the caller needs to resume, e.g. its own JSON
/// bookkeeping) stored beside it. \throws Error if HDF5 cannot write the file.
void write_checkpoint_hdf5(const std::filesystem::path& path, const sph::SolverState& state, const std::string& created_by,
                           const std::string& metadata = {});

/// Reads a checkpoint. \throws InputDataError naming the file: missing, another format or
/// version, arrays of different lengths.
/// \param[out] metadata if given, receives the text written with the state.
sph::SolverState read_checkpoint_hdf5(const std::filesystem::path& path, std::string* metadata = nullptr);

}  // namespace runout::io
