#pragma once
/// \file
/// Maps of an ensemble, cell by cell over its members' rasters on one grid (no files): the
/// probability that a value exceeds a threshold, and nearest-rank percentiles
/// (docs/pipelines.md, "Ensembles").

#include <vector>

namespace runout::post {

/// Per cell, the share of members whose value is above `threshold` (a cell a member's raster
/// does not reach holds NaN there and counts as not above). \param[in] members one raster per
/// member, all of the same size. \throws std::invalid_argument for no member or unequal sizes.
std::vector<float> exceedance_probability(const std::vector<std::vector<float>>& members, double threshold);

/// Per cell, the nearest-rank quantile q in [0, 1] over the members (NaN counted as 0: no
/// deposit where a member did not reach), the value at rank round(q (n - 1)) of the sorted n.
std::vector<float> member_percentile(const std::vector<std::vector<float>>& members, double q);

}  // namespace runout::post
