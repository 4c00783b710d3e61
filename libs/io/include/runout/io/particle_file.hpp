#pragma once
/// \file
/// The particle file (HDF5) that the fill stage writes and the solver reads; its schema is
/// docs/formats/particles_h5.md.

#include <filesystem>
#include <string>

#include "runout/core/particle_set.hpp"

namespace runout::io {

/// Schema version written to the `format_version` attribute.
inline constexpr int kParticleFormatVersion = 1;

/// Writes `particles`. \throws Error if HDF5 cannot write the file.
void write_particles_hdf5(const std::filesystem::path& path, const ParticleSet& particles, const std::string& created_by);

/// Reads and checks a particle file (format, version, equal lengths, finite values).
/// \throws InputDataError naming the file and the problem.
ParticleSet read_particles_hdf5(const std::filesystem::path& path);

}  // namespace runout::io
