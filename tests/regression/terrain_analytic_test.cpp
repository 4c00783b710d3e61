// Terrain stage against analytic surfaces written as GeoTIFFs: the TIN must stay within the
// tolerance of the DEM at every cell centre, checked with the test's own TIN evaluator.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <iostream>

#include "runout/core/error.hpp"
#include "support.hpp"
#include "stage_run.hpp"

namespace {

using runout::io::GridGeometry;
using Surface = std::function<double(double, double)>;  // local x, y [m] -> z [m]

constexpr double kX0 = 412000.0;   // world origin of the test grids (UTM 50N, Shenzhen)
constexpr double kY0 = 2505000.0;

GridGeometry grid_of(int columns, int rows, double cell) {
  GridGeometry grid;
  grid.columns = columns;
  grid.rows = rows;
  grid.cell_width = grid.cell_height = cell;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + rows * cell;
  return grid;
}

struct Check {
  double max_error = 0.0;
  double rms_error = 0.0;
  std::size_t cells = 0;
  std::size_t uncovered = 0;
};

/// Compares the TIN with the DEM values (the surface rounded to Float32, as stored) at every
/// cell centre where `evaluate(x, y)` holds.
Check check_against(const runout::TriangleMesh& mesh, const GridGeometry& grid, const Surface& surface,
                    const std::function<bool(double, double)>& evaluate = {}) {
  const runout::test::TinSampler sampler(mesh);
  Check check;
  double sum = 0.0;
  for (int r = 0; r < grid.rows; ++r) {
    for (int c = 0; c < grid.columns; ++c) {
      const double x = grid.centre_x(c), y = grid.centre_y(r);
      if (evaluate && !evaluate(x, y)) continue;
      const auto tin = sampler.height_at(x, y);
      if (!tin) {
        ++check.uncovered;
        continue;
      }
      const double dem = static_cast<float>(surface(x - kX0, y - kY0));
      const double error = std::abs(*tin - dem);
      check.max_error = std::max(check.max_error, error);
      sum += error * error;
      ++check.cells;
    }
  }
  check.rms_error = std::sqrt(sum / static_cast<double>(check.cells));
  return check;
}

runout::test::TerrainRun build(const std::string& name, const GridGeometry& grid, const Surface& surface,
                               nlohmann::json config, const std::function<bool(double, double)>& nodata = {}) {
  const auto folder = runout::test::temp_path("analytic_" + name);
  runout::test::write_test_geotiff(folder / "dem.tif", grid, 32650,
                                   [&](double x, double y) { return surface(x - kX0, y - kY0); }, nodata);
  config["dem"] = (folder / "dem.tif").string();
  return runout::test::run_terrain(config, folder / "out");
}

// Double rounding in two different plane evaluations (library vs test) of heights ~100 m.
constexpr double kRoundoff = 1e-9;

TEST(TerrainAnalytic, APlaneNeedsTwoTriangles) {
  const auto grid = grid_of(120, 80, 5.0);
  const Surface plane = [](double x, double y) { return 40.0 + 0.12 * x - 0.07 * y; };
  const auto run = build("plane", grid, plane, {{"tolerance_m", 0.1}});
  EXPECT_EQ(run.mesh.triangles.size(), 2u);
  EXPECT_EQ(run.mesh.vertices.size(), 4u);
  const Check check = check_against(run.mesh, grid, plane);
  EXPECT_EQ(check.uncovered, 0u);
  EXPECT_EQ(check.cells, grid.cell_count());
  EXPECT_LE(check.max_error, 1e-4);  // Float32 storage of heights up to 110 m
  EXPECT_EQ(run.summary["figures"]["triangles"], 2);
}

TEST(TerrainAnalytic, ParaboloidWithinToleranceAndConvergesAsOneOverTolerance) {
  const auto grid = grid_of(200, 200, 2.0);
  // Cap of curvature 1/R: linear interpolation error ~ h^2 / (8 R), so the triangle count
  // of an optimal approximation grows as 1/tolerance (Garland & Heckbert 1995, section 2).
  const Surface paraboloid = [](double x, double y) {
    const double dx = x - 190.0, dy = y - 210.0;
    return 120.0 - (dx * dx + dy * dy) / (2.0 * 400.0);
  };
  std::vector<double> tolerances = {0.4, 0.2, 0.1, 0.05};
  std::vector<double> triangles, rms;
  for (const double tolerance : tolerances) {
    const auto run = build("paraboloid_" + std::to_string(tolerance), grid, paraboloid, {{"tolerance_m", tolerance}});
    const Check check = check_against(run.mesh, grid, paraboloid);
    EXPECT_EQ(check.uncovered, 0u);
    EXPECT_LE(check.max_error, tolerance + kRoundoff) << "tolerance " << tolerance;
    EXPECT_NEAR(run.summary["figures"]["error"]["max_m"].get<double>(), check.max_error, 1e-6);
    triangles.push_back(static_cast<double>(run.mesh.triangles.size()));
    rms.push_back(check.rms_error);
  }
  for (std::size_t i = 1; i < tolerances.size(); ++i) {
    const double growth = triangles[i] / triangles[i - 1];
    // Halving the tolerance should double the count; greedy insertion on a finite grid is
    // not optimal, so accept 1.5x to 2.7x per halving.
    EXPECT_GT(growth, 1.5) << "tolerance " << tolerances[i];
    EXPECT_LT(growth, 2.7) << "tolerance " << tolerances[i];
    EXPECT_LT(rms[i], rms[i - 1]);
    std::cout << "paraboloid tolerance " << tolerances[i] << " m: " << triangles[i] << " triangles (x" << growth
              << "), RMS " << rms[i] << " m\n";
  }
}

TEST(TerrainAnalytic, SumOfSinesWithinToleranceAtEveryCell) {
  const auto grid = grid_of(300, 250, 4.0);
  const Surface sines = [](double x, double y) {
    return 200.0 + 20.0 * std::sin(x / 60.0) + 10.0 * std::sin(y / 35.0) + 5.0 * std::sin((x + y) / 20.0);
  };
  const double tolerance = 0.5;
  const auto run = build("sines", grid, sines, {{"tolerance_m", tolerance}});
  const Check check = check_against(run.mesh, grid, sines);
  EXPECT_EQ(check.uncovered, 0u);
  EXPECT_LE(check.max_error, tolerance + kRoundoff);
  EXPECT_LT(run.mesh.vertices.size(), grid.cell_count() / 4) << "simplification should drop most cells";
  EXPECT_NEAR(run.summary["figures"]["error"]["rms_m"].get<double>(), check.rms_error, 1e-6);
}

TEST(TerrainAnalytic, RefinePolygonIsFinerInsideCoarserOutside) {
  const auto grid = grid_of(200, 200, 2.0);
  const Surface sines = [](double x, double y) { return 50.0 + 8.0 * std::sin(x / 25.0) * std::cos(y / 30.0); };
  const auto folder = runout::test::temp_path("analytic_refine_inputs");
  // Refine square: local [100, 300] x [100, 300] (a quarter of the area).
  const std::string geojson = R"({"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32650"}},
    "features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[
    [412100,2505100],[412300,2505100],[412300,2505300],[412100,2505300],[412100,2505100]]]}}]})";
  std::ofstream(folder / "refine.geojson") << geojson;
  const auto run = build("refine", grid, sines,
                         {{"tolerance_m", 1.0}, {"refine", (folder / "refine.geojson").string()}, {"refine_tolerance_m", 0.1}});
  const auto inside = [](double x, double y) {
    return x > kX0 + 100 && x < kX0 + 300 && y > kY0 + 100 && y < kY0 + 300;
  };
  const Check fine = check_against(run.mesh, grid, sines, inside);
  const Check coarse = check_against(run.mesh, grid, sines, [&](double x, double y) { return !inside(x, y); });
  EXPECT_LE(fine.max_error, 0.1 + kRoundoff);
  EXPECT_LE(coarse.max_error, 1.0 + kRoundoff);
  EXPECT_GT(coarse.max_error, 0.1) << "outside the polygon the coarser tolerance should be used";
  std::size_t vertices_inside = 0;
  for (const auto& v : run.mesh.vertices)
    vertices_inside += inside(v[0] + run.mesh.origin[0], v[1] + run.mesh.origin[1]);
  const double density_inside = vertices_inside / 0.25, density_outside = (run.mesh.vertices.size() - vertices_inside) / 0.75;
  EXPECT_GT(density_inside, 3.0 * density_outside);
  EXPECT_LE(run.summary["figures"]["error"]["max_refined_m"].get<double>(), 0.1 + kRoundoff);
}

TEST(TerrainAnalytic, AreaOfInterestClipsTheTerrainExactly) {
  const auto grid = grid_of(150, 150, 2.0);
  const Surface bowl = [](double x, double y) { return 30.0 + 1e-3 * ((x - 150) * (x - 150) + (y - 150) * (y - 150)); };
  const auto folder = runout::test::temp_path("analytic_aoi_inputs");
  // An L-shaped AOI (area 200*100 + 100*100 = 30,000 m^2) inside the 300 m square.
  std::ofstream(folder / "aoi.geojson") << R"({"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32650"}},
    "features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[
    [412050,2505050],[412250,2505050],[412250,2505150],[412150,2505150],[412150,2505250],[412050,2505250],[412050,2505050]]]}}]})";
  const auto run = build("aoi", grid, bowl, {{"tolerance_m", 0.2}, {"aoi", (folder / "aoi.geojson").string()}});
  double area = 0.0;
  for (const auto& t : run.mesh.triangles) {
    const auto& a = run.mesh.vertices[t[0]];
    const auto& b = run.mesh.vertices[t[1]];
    const auto& c = run.mesh.vertices[t[2]];
    const double twice = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    EXPECT_GT(twice, 0.0) << "triangles are counter-clockwise seen from above";
    area += 0.5 * twice;
  }
  EXPECT_NEAR(area, 30000.0, 1e-6 * 30000.0);
  // L-shape membership with a margin `slack` [m] (vertices lie on the boundary itself).
  const auto in_l_shape = [](double x, double y, double slack) {
    const double u = x - kX0, v = y - kY0;
    const bool lower_bar = u >= 50 - slack && u <= 250 + slack && v >= 50 - slack && v <= 150 + slack;
    const bool upright = u >= 50 - slack && u <= 150 + slack && v >= 50 - slack && v <= 250 + slack;
    return lower_bar || upright;
  };
  for (const auto& v : run.mesh.vertices)
    EXPECT_TRUE(in_l_shape(v[0] + run.mesh.origin[0], v[1] + run.mesh.origin[1], 1e-6))
        << v[0] + run.mesh.origin[0] << ", " << v[1] + run.mesh.origin[1];
  const auto in_aoi = [&](double x, double y) { return in_l_shape(x, y, 0.0); };
  const Check check = check_against(run.mesh, grid, bowl, in_aoi);
  EXPECT_EQ(check.uncovered, 0u);
  EXPECT_LE(check.max_error, 0.2 + kRoundoff);
}

TEST(TerrainAnalytic, SmallNodataHolesAreFilledAndReported) {
  const auto grid = grid_of(100, 100, 3.0);
  const Surface plane = [](double x, double y) { return 10.0 + 0.05 * x + 0.02 * y; };
  const auto hole = [](double x, double y) {
    const double u = x - kX0 - 150, v = y - kY0 - 150;
    return u * u + v * v < 12.0 * 12.0;  // ~50 cells
  };
  const auto run = build("nodata", grid, plane, {{"tolerance_m", 0.1}}, hole);
  EXPECT_EQ(run.summary["nodata"]["holes_filled"], 1);
  EXPECT_GT(run.summary["nodata"]["cells_filled"].get<int>(), 40);
  // The harmonic fill of a plane is the plane: still two triangles.
  EXPECT_EQ(run.mesh.triangles.size(), 2u);
  const Check check = check_against(run.mesh, grid, plane);
  EXPECT_LE(check.max_error, 1e-4);
  // The same hole with a limit below its size is an input error.
  EXPECT_THROW(build("nodata_limit", grid, plane, {{"tolerance_m", 0.1}, {"nodata_max_hole_cells", 10}}, hole),
               runout::InputDataError);
}

}  // namespace
