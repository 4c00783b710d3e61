#pragma once
/// \file
/// `runout terrain`: DEM and/or contour lines -> error-bounded triangulated terrain
/// (docs/stages/terrain.md).

#include <string>

#include "runout/core/stage.hpp"

namespace runout::terrain {

/// Registers the terrain library's stages ("terrain") with `registry`.
void register_stages(core::StageRegistry& registry);

/// The CGAL release the triangulation was built with ("5.5.1"), for `--info`.
std::string cgal_version();

}  // namespace runout::terrain
