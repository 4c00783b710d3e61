// Outline comparison on known polygons: two squares of side a = 100 m, the simulated
// one offset by d = 20 m along x. By hand: TP = (a - d) a = 8000 m^2, FP = FN = d a = 2000 m^2,
// IoU = CSI = (a - d) / (a + d) = 2/3, precision = recall = 0.8, FoC = area ratio = 1;
// Hausdorff distance between the boundaries = d (at the vertices); mean boundary distance =
// d / 2 (each boundary: a d along the far edge, a d - d^2 along the inner edge, d^2 along the
// two partly shared edges, over a perimeter 4 a). In a study area of 1e6 m^2: TN = 988000 m^2,
// FPR = 2000 / 990000, D2PC = sqrt(0.2^2 + FPR^2).

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "runout/io/polygons.hpp"
#include "runout/post/compare.hpp"
#include "runout/post/probability.hpp"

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

// Two 3 x 3 thickness grids of 10 m cells (100 m^2), by hand, threshold 0.5 m each:
//   simulated  2  1  0        reference  1  0  0   (NaN: beyond the reference)
//              0  3  0.2                 0  2  1
//              0  0  4                   0  0  NaN
// Footprints: simulated {(0,0), (0,1), (1,1)} plus (2,2) beyond the reference; reference
// {(0,0), (1,1), (1,2)}. TP = (0,0), (1,1): 200 m^2; FP = (0,1): 100; FN = (1,2): 100.
// IoU = 200 / 400 = 0.5, hit rate 2/3, false alarms 1/3. Over the union of 4 cells the
// differences are 1, 1, 1, -0.8: bias 2.2 / 4 = 0.55 m, RMSE sqrt(3.64 / 4) = 0.9539 m, MAE
// 3.8 / 4 = 0.95 m; the 4 m cell beyond the reference (400 m^3) is counted apart.
TEST(RasterComparison, HandComputedGrids) {
  const double nan = std::nan("");
  const std::vector<double> simulated = {2, 1, 0, 0, 3, 0.2, 0, 0, 4};
  const std::vector<float> reference = {1, 0, 0, 0, 2, 1, 0, 0, static_cast<float>(nan)};
  const auto c = runout::post::compare_rasters(simulated, reference, 100.0, 0.5, 0.5);
  EXPECT_EQ(c.compared_cells, 8u);
  EXPECT_EQ(c.outside_reference, 1u);
  EXPECT_NEAR(c.simulated_volume_outside_reference, 400.0, 1e-12);
  EXPECT_NEAR(c.true_positive, 200.0, 1e-12);
  EXPECT_NEAR(c.false_positive, 100.0, 1e-12);
  EXPECT_NEAR(c.false_negative, 100.0, 1e-12);
  EXPECT_NEAR(c.intersection_over_union, 0.5, 1e-12);
  EXPECT_NEAR(c.hit_rate, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(c.false_alarm_ratio, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(c.thickness_bias, 0.55, 1e-7);
  EXPECT_NEAR(c.thickness_rmse, std::sqrt(3.64 / 4.0), 1e-7);
  EXPECT_NEAR(c.thickness_mae, 0.95, 1e-7);
  EXPECT_NEAR(c.simulated_volume, 620.0, 1e-5);
  EXPECT_NEAR(c.reference_volume, 400.0, 1e-5);
  // A different threshold for the reference moves only its footprint: at 1.5 m it is (1,1) alone.
  const auto strict = runout::post::compare_rasters(simulated, reference, 100.0, 0.5, 1.5);
  EXPECT_NEAR(strict.intersection_over_union, 1.0 / 3.0, 1e-12);
  EXPECT_THROW(runout::post::compare_rasters(simulated, std::vector<float>(9, static_cast<float>(nan)), 100.0, 0.5, 0.5),
               std::invalid_argument);
}

}  // namespace

namespace {

// Four members on three cells, by hand: cell 0 holds 0, 1, 2, 3 m; cell 1 is reached by two
// members (3 m each; the others' rasters do not cover it: NaN); cell 2 by none.
TEST(EnsembleMaps, ExceedanceAndPercentilesByHand) {
  const float nan = std::nanf("");
  const std::vector<std::vector<float>> members = {{0.0f, nan, nan}, {1.0f, 3.0f, nan}, {2.0f, nan, nan}, {3.0f, 3.0f, nan}};
  const auto above = runout::post::exceedance_probability(members, 1.5);
  EXPECT_FLOAT_EQ(above[0], 0.5f);
  EXPECT_FLOAT_EQ(above[1], 0.5f);
  EXPECT_FLOAT_EQ(above[2], 0.0f);
  // Nearest rank of 4 sorted values: q 0.1 -> rank 0, 0.5 -> rank 2 (round(1.5)), 0.9 -> rank 3.
  const auto p10 = runout::post::member_percentile(members, 0.1), p50 = runout::post::member_percentile(members, 0.5),
             p90 = runout::post::member_percentile(members, 0.9);
  EXPECT_FLOAT_EQ(p10[0], 0.0f);
  EXPECT_FLOAT_EQ(p50[0], 2.0f);
  EXPECT_FLOAT_EQ(p90[0], 3.0f);
  EXPECT_FLOAT_EQ(p50[1], 3.0f) << "0, 0, 3, 3: rank 2";
  EXPECT_FLOAT_EQ(p90[2], 0.0f);
  EXPECT_THROW(runout::post::exceedance_probability({{1.0f}, {1.0f, 2.0f}}, 0.5), std::invalid_argument);
}

// A reference larger than the run: its cells beyond the simulation's grid are misses, not
// ignored. The grids above, and beyond them three reference cells of 50 m^2 holding 2 m, 0.3 m
// and NoData: the 2 m one is in the reference's footprint. FN = 100 + 50 = 150 m^2, so
// IoU = 200 / 450 = 0.4444 and the hit rate 200 / 350; over the union (450 m^2, area-weighted)
// the differences sum to 220 - 100 = 120 m^3: bias 0.2667 m, RMSE sqrt((364 + 200) / 450) =
// 1.1195 m, MAE (380 + 100) / 450 = 1.0667 m; the reference volume gains 2.3 x 50 = 115 m^3.
TEST(RasterComparison, AReferenceBeyondTheGridCountsAsMissed) {
  const double nan = std::nan("");
  const std::vector<double> simulated = {2, 1, 0, 0, 3, 0.2, 0, 0, 4};
  const std::vector<float> reference = {1, 0, 0, 0, 2, 1, 0, 0, static_cast<float>(nan)};
  const runout::post::ReferenceBeyondGrid beyond{{2.0, 0.3, nan}, 50.0};
  const auto c = runout::post::compare_rasters(simulated, reference, 100.0, 0.5, 0.5, beyond);
  EXPECT_NEAR(c.false_negative, 150.0, 1e-12);
  EXPECT_NEAR(c.reference_area_beyond_grid, 50.0, 1e-12);
  EXPECT_NEAR(c.reference_area, 350.0, 1e-12);
  EXPECT_NEAR(c.intersection_over_union, 200.0 / 450.0, 1e-12);
  EXPECT_NEAR(c.hit_rate, 200.0 / 350.0, 1e-12);
  EXPECT_NEAR(c.thickness_bias, 120.0 / 450.0, 1e-7);
  EXPECT_NEAR(c.thickness_rmse, std::sqrt(564.0 / 450.0), 1e-7);
  EXPECT_NEAR(c.thickness_mae, 480.0 / 450.0, 1e-7);
  EXPECT_NEAR(c.reference_volume, 515.0, 1e-5);
}

}  // namespace
