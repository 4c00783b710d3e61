// Outline comparison on known polygons: two squares of side a = 100 m, the simulated
// one offset by d = 20 m along x. By hand: TP = (a - d) a = 8000 m^2, FP = FN = d a = 2000 m^2,
// IoU = CSI = (a - d) / (a + d) = 2/3, precision = recall = 0.8, FoC = area ratio = 1;
// Hausdorff distance between the boundaries = d (at the vertices); mean boundary distance =
// d / 2 (each boundary: a d along the far edge, a d - d^2 along the inner edge, d^2 along the
// two partly shared edges, over a perimeter 4 a). In a study area of 1e6 m^2: TN = 988000 m^2,
// FPR = 2000 / 990000, D2PC = sqrt(0.2^2 + FPR^2).

#include <gtest/gtest.h>

#include <cmath>

#include "runout/io/polygons.hpp"
#include "runout/post/compare.hpp"

namespace {

std::string square(double x0, double y0, double side) {
  const auto p = [](double x, double y) { return std::to_string(x) + " " + std::to_string(y); };
  return "POLYGON ((" + p(x0, y0) + ", " + p(x0 + side, y0) + ", " + p(x0 + side, y0 + side) + ", " + p(x0, y0 + side) + ", " +
         p(x0, y0) + "))";
}

TEST(OutlineComparison, TwoOffsetSquares) {
  const double a = 100.0, d = 20.0;
  const auto c = runout::post::compare_outlines(square(500000.0 + d, 4000000.0, a), square(500000.0, 4000000.0, a), 1e6, 0.1);
  EXPECT_NEAR(c.simulated_area, 1e4, 1e-6);
  EXPECT_NEAR(c.surveyed_area, 1e4, 1e-6);
  EXPECT_NEAR(c.true_positive, 8000.0, 1e-6);
  EXPECT_NEAR(c.false_positive, 2000.0, 1e-6);
  EXPECT_NEAR(c.false_negative, 2000.0, 1e-6);
  EXPECT_NEAR(c.intersection_over_union, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(c.critical_success_index, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(c.precision, 0.8, 1e-12);
  EXPECT_NEAR(c.recall, 0.8, 1e-12);
  EXPECT_NEAR(c.factor_of_conservativeness, 1.0, 1e-12);
  EXPECT_NEAR(c.area_ratio, 1.0, 1e-12);
  EXPECT_NEAR(c.true_negative, 988000.0, 1e-6);
  EXPECT_NEAR(c.false_positive_rate, 2000.0 / 990000.0, 1e-12);
  EXPECT_NEAR(c.distance_to_perfect_classification, std::hypot(0.2, 2000.0 / 990000.0), 1e-12);
  EXPECT_NEAR(c.hausdorff_distance, d, 1e-9);
  EXPECT_NEAR(c.mean_distance, d / 2.0, 1e-3);
}

TEST(OutlineComparison, IdenticalOutlinesAreAPerfectMatchAndNoStudyAreaLeavesD2pcUndefined) {
  const auto c = runout::post::compare_outlines(square(0, 0, 50), square(0, 0, 50), 0.0, 1.0);
  EXPECT_NEAR(c.intersection_over_union, 1.0, 1e-12);
  EXPECT_NEAR(c.hausdorff_distance, 0.0, 1e-9);
  EXPECT_NEAR(c.mean_distance, 0.0, 1e-9);
  EXPECT_TRUE(std::isnan(c.distance_to_perfect_classification));
  EXPECT_THROW(runout::post::compare_outlines("LINESTRING (0 0, 1 1)", square(0, 0, 1), 0.0, 1.0), std::invalid_argument);
}

// Rings under the even-odd rule: an outer square with a hole counts only the ring between.
TEST(OutlineComparison, RingsWithAHoleFollowTheEvenOddRule) {
  const std::vector<std::vector<std::array<double, 3>>> rings = {
      {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}}, {{4, 4, 0}, {6, 4, 0}, {6, 6, 0}, {4, 6, 0}}};
  const auto c = runout::post::compare_outlines(runout::io::polygon_wkt_of_rings(rings), square(0, 0, 10), 0.0, 1.0);
  EXPECT_NEAR(c.simulated_area, 96.0, 1e-9);
  EXPECT_NEAR(c.recall, 0.96, 1e-12);
}

}  // namespace
