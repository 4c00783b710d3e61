// The synthetic Shenzhen-like site against the figures of docs/shenzhen_site.md
// section 9, which were computed independently of this code (exact integrals per segment and a
// 1 m grid in a separate script): the published elevations it must honour (lip 17 m above the
// pit floor, a slope of at most 22 deg, the fill from 46 m to 160 m), its volume (5.8-6.3
// million m^3 in the issue) and the reconstructed outline's area (0.38 km^2).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "runout/site/shenzhen_site.hpp"

namespace {

using namespace runout::site;

TEST(ShenzhenSite, HonoursThePublishedElevations) {
  EXPECT_NEAR(bedrock_elevation(0, 0), 67.0, 1e-12) << "the lip crest";
  EXPECT_NEAR(bedrock_elevation(0, -100), 50.0, 1e-12) << "the pit floor, 17 m below the lip";
  EXPECT_NEAR(bedrock_elevation(0, 101), 40.0, 1e-12) << "the foot of the slope below the lip";
  EXPECT_NEAR(bedrock_elevation(0, 940), 40.0 - 0.005 * (940 - 101), 1e-9) << "the plain at the outline's toe (35.80 rounded)";
  EXPECT_NEAR(bedrock_elevation(500, -100), 149.2, 0.05) << "the hills beside the pit";
  EXPECT_NEAR(landfill_toe_y(), 70.204, 0.001);
  EXPECT_NEAR(landfill_top(landfill_toe_y()), 46.0, 1e-9) << "the fill's north edge at 46 m";
  EXPECT_NEAR(landfill_top(-300), 160.0, 1e-12) << "its south edge at 160 m";
  EXPECT_NEAR(centreline_elevation(landfill_toe_y()), 46.0, 1e-9);
  EXPECT_EQ(fill_thickness(0, landfill_toe_y() + 1.0), 0.0);
  EXPECT_EQ(fill_thickness(900, -100), 0.0) << "no fill on the hills";
  // Steepest descent along the flow path, north of the crest: "up to 22 deg".
  double steepest = 0.0;
  for (double y = 0.0; y < 1600.0; y += 0.25)
    steepest = std::max(steepest, std::atan((centreline_elevation(y) - centreline_elevation(y + 0.25)) / 0.25) * 180.0 / std::numbers::pi);
  EXPECT_NEAR(steepest, 21.85, 0.05);
  // The plain's fall is an option (a probe of the site's assumptions): it moves the plain and
  // nothing south of the slope's foot, so the fill is the same.
  EXPECT_NEAR(bedrock_elevation(0, 940, 0.02), 40.0 - 0.02 * (940 - 101), 1e-9);
  EXPECT_NEAR(bedrock_elevation(0, 101, 0.02), 40.0, 1e-12);
  for (const double y : {-300.0, -100.0, 0.0, 50.0, 70.0})
    for (const double x : {0.0, 100.0, 300.0}) EXPECT_EQ(bedrock_elevation(x, y, 0.02), bedrock_elevation(x, y)) << x << ", " << y;
}

// The fill volume on the 5 m raster of the stage (cell-centre samples), and the analytic
// volume it approximates (6.0447e6 m^3); the terraced top keeps the volume within 0.1 %.
TEST(ShenzhenSite, FillVolumeIsTheDocumentedSixMillionCubicMetres) {
  for (const int terraces : {0, 10}) {
    double volume = 0.0;
    std::size_t cells = 0;
    for (double x = -997.5; x < 1000.0; x += 5.0)
      for (double y = -897.5; y < 1600.0; y += 5.0) {
        const double t = fill_thickness(x, y, terraces);
        volume += 25.0 * t;
        cells += t > 0 ? 1 : 0;
      }
    if (terraces == 0) {
      EXPECT_NEAR(volume, 6.0444e6, 0.001 * 6.0444e6);
      EXPECT_EQ(cells, 5638u);
    } else {
      EXPECT_NEAR(volume, 6.048e6, 0.001 * 6.048e6);
    }
    EXPECT_GT(volume, 5.8e6);
    EXPECT_LT(volume, 6.3e6);
  }
}

TEST(ShenzhenSite, ReconstructedOutlineHasThePublishedSize) {
  const auto ring = reconstructed_deposit_outline();
  ASSERT_EQ(ring.size(), 56u);
  double area = 0.0, min_y = 1e9, max_y = -1e9, max_x = 0.0;
  for (std::size_t k = 0; k < ring.size(); ++k) {
    const auto& p = ring[k];
    const auto& q = ring[(k + 1) % ring.size()];
    area += 0.5 * (p[0] * q[1] - q[0] * p[1]);
    min_y = std::min(min_y, p[1]);
    max_y = std::max(max_y, p[1]);
    max_x = std::max(max_x, std::abs(p[0]));
  }
  EXPECT_NEAR(area, 381800.0, 1e-6) << "counter-clockwise, 0.38 km^2";
  EXPECT_NEAR(max_y - min_y, 1100.0, 1e-9) << "1100 m long";
  EXPECT_NEAR(2 * max_x, 630.0, 1e-9) << "630 m wide at most";
}

}  // namespace
