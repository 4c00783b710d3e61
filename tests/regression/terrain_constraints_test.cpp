// Breaklines and spot heights: constraints that carry what a DEM grid or contours miss.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "support.hpp"
#include "stage_run.hpp"

namespace {

constexpr double kX0 = 500000.0, kY0 = 4100000.0;  // UTM 33N
const std::string kCrs = R"("crs":{"type":"name","properties":{"name":"EPSG:32633"}})";

runout::io::GridGeometry roof_grid() {
  runout::io::GridGeometry grid;
  grid.columns = 150;
  grid.rows = 100;
  grid.cell_width = grid.cell_height = 2.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + 200.0;
  return grid;
}

/// A roof: two planes meeting in a ridge along local x = 100 + 0.5 y, oblique to the grid so
/// that the cell centres cannot show where it runs.
double roof(double x, double y) { return 100.0 - 0.3 * std::abs((x - kX0) - 100.0 - 0.5 * (y - kY0)); }

TEST(TerrainConstraints, BreaklineAlongARidgeMakesTheTinExact) {
  const auto folder = runout::test::temp_path("constraints_breakline");
  const auto grid = roof_grid();
  runout::test::write_test_geotiff(folder / "roof.tif", grid, 32633, roof);
  // The breakline runs beyond the DEM on both ends: the stage clips it at the domain boundary,
  // where the crossing vertices must take the breakline's height (100 m), not a mean with the boundary's.
  std::ofstream(folder / "ridge.geojson") << "{\"type\":\"FeatureCollection\"," << kCrs
                                          << R"(,"features":[{"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[500090,4099980,100],[500210,4100220,100]]}}]})";
  const double tolerance = 0.05;
  const auto with = runout::test::run_terrain(
      {{"dem", (folder / "roof.tif").string()}, {"breaklines", (folder / "ridge.geojson").string()}, {"tolerance_m", tolerance}},
      folder / "with");
  const auto without =
      runout::test::run_terrain({{"dem", (folder / "roof.tif").string()}, {"tolerance_m", tolerance}}, folder / "without");

  // Two planes are exact with the ridge as an edge: the error is Float32 storage only.
  EXPECT_LE(with.summary["figures"]["error"]["max_m"].get<double>(), 1e-4);
  EXPECT_LE(with.mesh.triangles.size(), 8u);
  // Without it, greedy insertion has to trace the ridge with cells on both sides.
  EXPECT_GT(without.mesh.triangles.size(), 100u);
  std::size_t crossings = 0;
  for (std::size_t i = 0; i < with.mesh.vertices.size(); ++i) {
    if (with.mesh.vertex_source[i] != static_cast<std::uint8_t>(runout::VertexSource::intersection)) continue;
    ++crossings;
    EXPECT_NEAR(with.mesh.vertices[i][2], 100.0, 1e-9);
  }
  EXPECT_EQ(crossings, 2u);
}

TEST(TerrainConstraints, SpotHeightCarriesTheSummitAboveTheTopContour) {
  const auto folder = runout::test::temp_path("constraints_spot");
  // A cone z = 200 - 0.5 r: circular contours every 10 m from r = 20 m (190 m) to r = 200 m (100 m).
  std::ostringstream contours;
  contours.precision(12);
  contours << "{\"type\":\"FeatureCollection\"," << kCrs << ",\"features\":[";
  for (int k = 1; k <= 10; ++k) {
    const double radius = 20.0 * k;
    contours << (k > 1 ? "," : "") << R"({"type":"Feature","properties":{"ELEV":)" << 200.0 - 0.5 * radius
             << R"(},"geometry":{"type":"LineString","coordinates":[)";
    for (int i = 0; i <= 72; ++i) {
      const double angle = 2.0 * std::numbers::pi * (i % 72) / 72.0;
      contours << (i ? "," : "") << "[" << kX0 + radius * std::cos(angle) << "," << kY0 + radius * std::sin(angle) << "]";
    }
    contours << "]}}";
  }
  contours << "]}";
  std::ofstream(folder / "cone.geojson") << contours.str();
  std::ofstream(folder / "summit.geojson") << "{\"type\":\"FeatureCollection\"," << kCrs
                                           << R"(,"features":[{"type":"Feature","properties":{"height":200.0},"geometry":{"type":"Point","coordinates":[500000,4100000]}}]})";
  const nlohmann::json base = {{"contours", (folder / "cone.geojson").string()}, {"contour_elevation_field", "ELEV"}};
  auto with_spot = base;
  with_spot["spot_heights"] = (folder / "summit.geojson").string();
  with_spot["spot_height_field"] = "height";
  const auto without = runout::test::run_terrain(base, folder / "without");
  const auto with = runout::test::run_terrain(with_spot, folder / "with");
  EXPECT_DOUBLE_EQ(without.summary["figures"]["elevation_m"]["max"].get<double>(), 190.0);  // flat top
  EXPECT_DOUBLE_EQ(with.summary["figures"]["elevation_m"]["max"].get<double>(), 200.0);
  const runout::test::TinSampler sampler(with.mesh);
  EXPECT_NEAR(*sampler.height_at(kX0, kY0), 200.0, 1e-9);
  // Halfway to the top contour the cone is at 195 m; the TIN is within the 10 m interval of it.
  EXPECT_NEAR(*sampler.height_at(kX0 + 10.0, kY0), 195.0, 10.0);
  EXPECT_EQ(with.summary["inputs"]["spot_heights"]["points"], 1);
}

}  // namespace
