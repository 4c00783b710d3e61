#pragma once
// What the solver's translation units share (solver.cpp, pair_passes.cpp, terrain_contact.cpp).

#include "runout/sph/vec3.hpp"

namespace runout::sph::detail {

inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Particles per OpenMP work item of the per-particle loops. Dynamic scheduling, because soil
/// and wall particles (which most loops skip) lie in blocks of the cell order, and a static
/// split leaves one core with most of the soil (docs/benchmarks.md). Results do not depend on
/// the schedule: each particle sums over its own list in a fixed order and writes only its own
/// entries.
inline constexpr int kChunk = 256;

/// Below this det M a particle has too few neighbours for a 3D moment matrix and keeps B = I.
inline constexpr double kMinimumMomentDeterminant = 1e-3;

}  // namespace runout::sph::detail
