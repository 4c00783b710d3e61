#pragma once
/// \file
/// An axis-aligned box, the region a scene's boundary particles and terrain cover.

#include "runout/sph/vec3.hpp"

namespace runout::sph {

/// An axis-aligned box [m].
struct Box3 {
  Vec3 min{0, 0, 0};
  Vec3 max{0, 0, 0};
};

}  // namespace runout::sph
