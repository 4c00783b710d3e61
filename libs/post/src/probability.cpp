#include "runout/post/probability.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace runout::post {

namespace {

void check(const std::vector<std::vector<float>>& members) {
  if (members.empty()) throw std::invalid_argument("ensemble maps: no member");
  for (const auto& raster : members)
    if (raster.size() != members.front().size()) throw std::invalid_argument("ensemble maps: the members' rasters differ in size");
}

}  // namespace

std::vector<float> exceedance_probability(const std::vector<std::vector<float>>& members, double threshold) {
  check(members);
  std::vector<float> probability(members.front().size(), 0.0f);
  const double share = 1.0 / static_cast<double>(members.size());
  for (std::size_t k = 0; k < probability.size(); ++k) {
    double p = 0.0;
    for (const auto& raster : members) p += raster[k] > threshold ? share : 0.0;  // NaN compares false
    probability[k] = static_cast<float>(p);
  }
  return probability;
}

std::vector<float> member_percentile(const std::vector<std::vector<float>>& members, double q) {
  check(members);
  if (!(q >= 0.0 && q <= 1.0)) throw std::invalid_argument("ensemble maps: a quantile must be in [0, 1]");
  std::vector<float> result(members.front().size());
  std::vector<float> values(members.size());
  const std::size_t rank = static_cast<std::size_t>(std::llround(q * static_cast<double>(members.size() - 1)));
  for (std::size_t k = 0; k < result.size(); ++k) {
    for (std::size_t m = 0; m < members.size(); ++m) values[m] = std::isnan(members[m][k]) ? 0.0f : members[m][k];
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(rank), values.end());
    result[k] = values[rank];
  }
  return result;
}

}  // namespace runout::post
