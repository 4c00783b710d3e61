// Fill stage: particle volume against exact volumes of a prism, a wedge between two inclined
// planes, and a bowl, with convergence as dx shrinks.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>

#include "stage_run.hpp"
#include "runout/io/terrain_file.hpp"
#include "support.hpp"

namespace {

constexpr double kX0 = 500000.0, kY0 = 4000000.0;  // UTM 33N
const std::string kCrs = R"("crs":{"type":"name","properties":{"name":"EPSG:32633"}})";

/// A planar terrain z = slope_x x over local [0.3, 200.3] x [0.3, 150.3] (not aligned with any lattice).
std::filesystem::path write_plane_terrain(const std::filesystem::path& folder, double slope_x) {
  const auto mesh = runout::test::grid_mesh(0.3, 0.3, 20, 15, 10.0, [=](double x, double) { return 100.0 + slope_x * x; },
                                            {kX0, kY0, 0.0}, 32633);
  runout::io::write_terrain_hdf5(folder / "terrain.h5", mesh, "test");
  return folder / "terrain.h5";
}

double relative_error(const runout::test::FillRun& run, double exact) {
  return (run.summary["figures"]["volume_particles_m3"].get<double>() - exact) / exact;
}

TEST(FillVolume, TriangularPrismUnderAPolygonMatchesAreaTimesDepth) {
  const auto folder = runout::test::temp_path("fill_prism");
  const auto terrain = write_plane_terrain(folder, 0.05);
  // Triangle (13.37, 17.21), (157.83, 29.05), (61.49, 133.71) local; area by the shoelace formula.
  std::ofstream(folder / "source.geojson")
      << "{\"type\":\"FeatureCollection\"," << kCrs
      << R"(,"features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[500013.37,4000017.21],[500157.83,4000029.05],[500061.49,4000133.71],[500013.37,4000017.21]]]}}]})";
  const double area = 0.5 * std::abs((157.83 - 13.37) * (133.71 - 17.21) - (61.49 - 13.37) * (29.05 - 17.21));
  const double depth = 20.0;
  const double exact = area * depth;
  std::vector<double> errors;
  for (const double dx : {4.0, 2.0, 1.0}) {  // 5, 10 and 20 layers
    const auto run = runout::test::run_fill(
        {{"terrain", terrain.string()}, {"source_polygon", (folder / "source.geojson").string()}, {"depth_m", depth}, {"dx_m", dx}},
        folder / ("out_" + std::to_string(dx)));
    errors.push_back(relative_error(run, exact));
    EXPECT_LT(std::abs(errors.back()), 0.01) << "dx " << dx;
    // The stage's own reference (depth times the polygon's area after reprojection to local metres).
    EXPECT_NEAR(run.summary["figures"]["volume_reference_m3"].get<double>(), exact, 1e-9 * exact);
    std::cout << "prism dx " << dx << " m: " << run.particles.size() << " particles, volume error " << 100 * errors.back() << "%\n";
  }
  EXPECT_LT(std::abs(errors.back()), std::abs(errors.front()));
}

TEST(FillVolume, WedgeBetweenTwoInclinedPlanes) {
  const auto folder = runout::test::temp_path("fill_wedge");
  // Base: the terrain z = 100 + 0.1 x. Top: z = 100 + 0.1 x + 0.2 (x - 50.3), a raster wider
  // than the terrain. Fill over x in [50.3, 200.3], y in [0.3, 150.3]:
  // V = 0.2 * 150^2 / 2 * 150 = 337,500 m^3, up to 30 m thick.
  const auto terrain = write_plane_terrain(folder, 0.1);
  runout::io::GridGeometry grid;
  grid.columns = 230;
  grid.rows = 180;
  grid.cell_width = grid.cell_height = 1.0;
  grid.origin_x = kX0 - 15.0;
  grid.origin_y = kY0 + 165.0;
  runout::test::write_test_geotiff(folder / "top.tif", grid, 32633, [](double x, double) {
    const double u = x - kX0;
    return 100.0 + 0.1 * u + 0.2 * (u - 50.3);
  });
  const double exact = 0.2 * 150.0 * 150.0 / 2.0 * 150.0;
  std::vector<double> errors;
  for (const double dx : {6.0, 3.0, 1.5}) {  // thickest part 5, 10, 20 dx
    const auto run = runout::test::run_fill({{"terrain", terrain.string()}, {"top_surface", (folder / "top.tif").string()}, {"dx_m", dx}},
                                            folder / ("out_" + std::to_string(dx)));
    errors.push_back(relative_error(run, exact));
    EXPECT_LT(std::abs(errors.back()), 0.01) << "dx " << dx;
    std::cout << "wedge dx " << dx << " m: " << run.particles.size() << " particles, volume error " << 100 * errors.back() << "%\n";
  }
  EXPECT_LT(std::abs(errors.back()), std::abs(errors.front()));
}

// A cone of thickness 10 (1 - r / 40) m on a level terrain, at dx = 2 m: its feathered rim
// makes columns of a few hundredths of dx^3. With the default bound (0.1 dx^3) each is merged
// into its nearest larger neighbour: exactly the columns whose one particle is below the bound
// without merging, the volume kept to round-off, and the whole within 1% of the raster's
// integral and of the cone's pi R^2 h / 3.
TEST(FillVolume, ThinRimColumnsMergeWithTheVolumeKept) {
  const auto folder = runout::test::temp_path("fill_thin_rim");
  const auto terrain = write_plane_terrain(folder, 0.0);
  constexpr double R = 40.0, h = 10.0, dx = 2.0;
  runout::io::GridGeometry grid;
  grid.columns = 200;
  grid.rows = 150;
  grid.cell_width = grid.cell_height = 1.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + 150.0;
  runout::test::write_test_geotiff(folder / "cone.tif", grid, 32633, [&](double x, double y) {
    const double r = std::hypot(x - kX0 - 100.0, y - kY0 - 75.0);
    return std::max(0.0, h * (1.0 - r / R));
  });
  const nlohmann::json options = {{"terrain", terrain.string()}, {"thickness", (folder / "cone.tif").string()}, {"dx_m", dx}};
  auto unmerged_options = options;
  unmerged_options["min_column_volume_fraction"] = 0.0;
  const auto merged = runout::test::run_fill(options, folder / "merged");
  const auto unmerged = runout::test::run_fill(unmerged_options, folder / "unmerged");
  const double bound = 0.1 * dx * dx * dx;
  std::size_t light = 0;
  double light_volume = 0.0;
  for (const double v : unmerged.particles.volume)
    if (v < bound) {
      ++light;
      light_volume += v;
    }
  ASSERT_GT(light, 10u) << "the rim makes light particles without merging";
  const auto& report = merged.summary["figures"]["thin_columns_merged"];
  EXPECT_EQ(report["columns"].get<std::size_t>(), light);
  EXPECT_NEAR(report["volume_m3"].get<double>(), light_volume, 1e-9 * light_volume);
  EXPECT_EQ(unmerged.summary["figures"]["thin_columns_merged"]["columns"], 0);
  EXPECT_LE(report["farthest_m"].get<double>(), 2.0 * dx) << "into a column beside or across a corner";
  EXPECT_EQ(merged.particles.size(), unmerged.particles.size() - light) << "merging adds no layer at dx = 2 m";
  EXPECT_GE(*std::min_element(merged.particles.volume.begin(), merged.particles.volume.end()), bound);
  const double volume = merged.summary["figures"]["volume_particles_m3"].get<double>();
  EXPECT_NEAR(volume, unmerged.summary["figures"]["volume_particles_m3"].get<double>(), 1e-12 * volume);
  const double integral = merged.summary["figures"]["volume_reference_m3"].get<double>();
  const double cone = std::numbers::pi * R * R * h / 3.0;
  EXPECT_LT(std::abs(volume - integral), 0.01 * integral);
  EXPECT_LT(std::abs(integral - cone), 0.01 * cone);
  std::cout << "cone at dx 2 m: " << light << " rim columns (" << light_volume << " m^3) merged; volume " << volume << " m^3, raster "
            << integral << ", cone " << cone << "\n";
}

TEST(FillVolume, BowlFilledToItsRim) {
  const auto folder = runout::test::temp_path("fill_bowl");
  // Terrain: a paraboloid bowl z = 300 + H r^2 / R^2 (R = 60 m, H = 20 m), through the terrain
  // stage at 0.01 m tolerance. Top: a level surface at the rim, z = 300 + H. The water-filled
  // volume of a paraboloid of revolution is pi R^2 H / 2 = 113,097 m^3.
  constexpr double R = 60.0, H = 20.0;
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 200;
  grid.cell_width = grid.cell_height = 1.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + 200.0;
  const auto bowl = [&](double x, double y) {
    const double u = x - kX0 - 100.0, v = y - kY0 - 100.0;
    return 300.0 + H * (u * u + v * v) / (R * R);
  };
  runout::test::write_test_geotiff(folder / "bowl.tif", grid, 32633, bowl);
  runout::test::write_test_geotiff(folder / "rim.tif", grid, 32633, [&](double, double) { return 300.0 + H; });
  runout::test::run_terrain({{"dem", (folder / "bowl.tif").string()}, {"tolerance_m", 0.01}}, folder / "terrain");
  const double analytic = std::numbers::pi * R * R * H / 2.0;
  // The terrain stage's TIN lies within 0.01 m of the bowl, so the fill between it and the rim
  // differs from the analytic volume by up to pi R^2 0.01 m (0.1%). Convergence is measured
  // against the exact volume under the rim of the TIN itself: per triangle, the rim minus the
  // TIN is linear and its positive part integrates in closed form.
  const auto tin = runout::io::read_terrain_hdf5(folder / "terrain" / "terrain.h5");
  double exact = 0.0;
  for (const auto& t : tin.triangles) {
    const auto& a = tin.vertices[t[0]];
    const auto& b = tin.vertices[t[1]];
    const auto& c = tin.vertices[t[2]];
    const double area = 0.5 * std::abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    std::array<double, 3> d = {300.0 + H - a[2], 300.0 + H - b[2], 300.0 + H - c[2]};
    std::sort(d.begin(), d.end());  // d[0] <= d[1] <= d[2]
    if (d[0] >= 0) exact += area * (d[0] + d[1] + d[2]) / 3.0;
    else if (d[1] >= 0) exact += area * ((d[0] + d[1] + d[2]) / 3.0 + std::pow(-d[0], 3) / (3.0 * (d[1] - d[0]) * (d[2] - d[0])));
    else if (d[2] > 0) exact += area * std::pow(d[2], 3) / (3.0 * (d[2] - d[0]) * (d[2] - d[1]));
  }
  EXPECT_NEAR(exact, analytic, 0.001 * analytic);
  std::vector<double> errors;
  for (const double dx : {4.0, 2.0, 1.0}) {  // 5, 10 and 20 dx deep at the centre
    const auto run = runout::test::run_fill(
        {{"terrain", (folder / "terrain" / "terrain.h5").string()}, {"top_surface", (folder / "rim.tif").string()}, {"dx_m", dx}},
        folder / ("out_" + std::to_string(dx)));
    errors.push_back(relative_error(run, exact));
    EXPECT_LT(std::abs(relative_error(run, analytic)), 0.01) << "dx " << dx;
    std::cout << "bowl dx " << dx << " m: " << run.particles.size() << " particles, volume error " << 100 * errors.back()
              << "% against the TIN's exact volume, " << 100 * relative_error(run, analytic) << "% against pi R^2 H / 2\n";
  }
  EXPECT_LT(std::abs(errors.back()), std::abs(errors.front()));
}

}  // namespace
