#include "runout/post/compare.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "runout/io/polygons.hpp"
#include "runout/io/vector.hpp"

namespace runout::post {

std::optional<std::string> read_deposit_outline(const std::filesystem::path& post_folder) {
  const std::filesystem::path file = post_folder / "deposit_outline.gpkg";
  if (!std::filesystem::exists(file)) return std::nullopt;
  std::vector<std::vector<std::array<double, 3>>> rings;
  for (const auto& feature : io::read_vector(file, "deposit outline", {}).features)
    for (const auto& part : feature.parts) rings.push_back(part);
  return io::polygon_wkt_of_rings(rings);
}

OutlineComparison compare_outlines(const std::string& simulated_wkt, const std::string& surveyed_wkt, double study_area, double step) {
  if (!(step > 0)) throw std::invalid_argument("outline comparison: the sampling step must be positive");
  const io::PolygonGeometry simulated(simulated_wkt, "simulated outline");
  const io::PolygonGeometry surveyed(surveyed_wkt, "surveyed outline");
  OutlineComparison c;
  c.simulated_area = simulated.area();
  c.surveyed_area = surveyed.area();
  c.true_positive = simulated.intersection_area(surveyed);
  c.false_positive = c.simulated_area - c.true_positive;
  c.false_negative = c.surveyed_area - c.true_positive;
  const double union_area = c.true_positive + c.false_positive + c.false_negative;
  c.area_ratio = c.surveyed_area > 0 ? c.simulated_area / c.surveyed_area : std::numeric_limits<double>::quiet_NaN();
  c.intersection_over_union = union_area > 0 ? c.true_positive / union_area : 0.0;
  c.critical_success_index = c.intersection_over_union;  // TP / (TP + FP + FN): the same areas
  c.precision = c.simulated_area > 0 ? c.true_positive / c.simulated_area : 0.0;
  c.recall = c.surveyed_area > 0 ? c.true_positive / c.surveyed_area : 0.0;
  c.factor_of_conservativeness = c.surveyed_area > 0 ? c.simulated_area / c.surveyed_area : std::numeric_limits<double>::quiet_NaN();
  if (study_area > union_area) {
    c.true_negative = study_area - union_area;
    c.false_positive_rate = c.false_positive / (c.false_positive + c.true_negative);
    c.distance_to_perfect_classification = std::hypot(1.0 - c.recall, c.false_positive_rate);
  } else {
    c.true_negative = c.false_positive_rate = c.distance_to_perfect_classification = std::numeric_limits<double>::quiet_NaN();
  }
  const auto [largest_ab, mean_ab] = simulated.boundary_distances_to(surveyed, step);
  const auto [largest_ba, mean_ba] = surveyed.boundary_distances_to(simulated, step);
  c.hausdorff_distance = std::max(largest_ab, largest_ba);
  c.mean_distance = 0.5 * (mean_ab + mean_ba);
  return c;
}

}  // namespace runout::post

namespace runout::post {

RasterComparison compare_rasters(const std::vector<double>& simulated, const std::vector<float>& reference, double cell_area,
                                 double simulated_threshold, double reference_threshold, const ReferenceBeyondGrid& beyond) {
  if (simulated.size() != reference.size()) throw std::invalid_argument("raster comparison: the two grids differ in size");
  RasterComparison c;
  double union_area = 0, sum = 0, sum_squares = 0, sum_absolute = 0;  // area-weighted over the union [m^2, m^3, m^4, m^3]
  const auto add_difference = [&](double difference, double area) {
    union_area += area;
    sum += difference * area;
    sum_squares += difference * difference * area;
    sum_absolute += std::abs(difference) * area;
  };
  for (std::size_t k = 0; k < simulated.size(); ++k) {
    const double s = std::isnan(simulated[k]) ? 0.0 : simulated[k];
    if (std::isnan(reference[k])) {
      ++c.outside_reference;
      c.simulated_volume_outside_reference += s * cell_area;
      continue;
    }
    const double r = reference[k];
    ++c.compared_cells;
    c.simulated_volume += s * cell_area;
    c.reference_volume += r * cell_area;
    const bool in_simulated = s >= simulated_threshold, in_reference = r >= reference_threshold;
    if (!in_simulated && !in_reference) continue;
    c.true_positive += in_simulated && in_reference ? cell_area : 0.0;
    c.false_positive += in_simulated && !in_reference ? cell_area : 0.0;
    c.false_negative += !in_simulated && in_reference ? cell_area : 0.0;
    add_difference(s - r, cell_area);
  }
  if (c.compared_cells == 0) throw std::invalid_argument("raster comparison: the reference covers no cell of the deposit's grid");
  // Beyond the grid the simulation has no deposit: the reference's cells there are misses.
  for (const double r : beyond.thickness) {
    if (std::isnan(r)) continue;
    c.reference_volume += r * beyond.cell_area;
    if (r < reference_threshold) continue;
    c.false_negative += beyond.cell_area;
    c.reference_area_beyond_grid += beyond.cell_area;
    add_difference(-r, beyond.cell_area);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  c.simulated_area = c.true_positive + c.false_positive;
  c.reference_area = c.true_positive + c.false_negative;
  const double united = c.true_positive + c.false_positive + c.false_negative;
  c.intersection_over_union = united > 0 ? c.true_positive / united : nan;
  c.hit_rate = c.reference_area > 0 ? c.true_positive / c.reference_area : nan;
  c.false_alarm_ratio = c.simulated_area > 0 ? c.false_positive / c.simulated_area : nan;
  c.thickness_bias = union_area > 0 ? sum / union_area : nan;
  c.thickness_rmse = union_area > 0 ? std::sqrt(sum_squares / union_area) : nan;
  c.thickness_mae = union_area > 0 ? sum_absolute / union_area : nan;
  return c;
}

}  // namespace runout::post
