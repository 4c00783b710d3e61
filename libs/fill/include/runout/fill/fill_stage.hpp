#pragma once
/// \file
/// `runout fill`: a source volume (top and base surfaces, a thickness raster, or a source
/// polygon with a depth or failure surface) -> SPH particles with a geostatic initial state
/// (docs/stages/fill.md).

#include "runout/core/stage.hpp"

namespace runout::fill {

/// Registers the fill library's stages ("fill") with `registry`.
void register_stages(core::StageRegistry& registry);

}  // namespace runout::fill
