#pragma once
/// \file
/// A point or vector in 3D [m, m/s, m/s^2 as the field says], as the particle arrays hold them.

#include <array>

namespace runout::sph {

using Vec3 = std::array<double, 3>;

}  // namespace runout::sph
