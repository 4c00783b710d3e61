#pragma once
/// \file
/// `runout post`: a finished simulate run -> the deposit thickness raster (GeoTIFF), its outline
/// at a thickness threshold (GeoJSON and GeoPackage), the runout metrics of docs/model.md and the
/// kinetic-energy history (post.json, metrics.csv) (docs/stages/post.md).

#include "runout/core/stage.hpp"

namespace runout::post {

/// Registers the post library's stages ("post") with `registry`.
void register_stages(core::StageRegistry& registry);

}  // namespace runout::post
