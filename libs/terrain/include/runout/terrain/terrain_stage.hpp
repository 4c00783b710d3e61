#pragma once
/// \file
/// `runout terrain`: DEM and/or contour lines -> error-bounded triangulated terrain
/// (docs/stages/terrain.md).

#include "runout/core/stage.hpp"

namespace runout::terrain {

/// Registers the terrain library's stages ("terrain") with `registry`.
void register_stages(core::StageRegistry& registry);

}  // namespace runout::terrain
