#include "runout/post/compare.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "runout/io/polygons.hpp"

namespace runout::post {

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
