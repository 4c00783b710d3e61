// Fill stage on the bundled real DEM: a Gaussian mound given as a thickness raster over the
// La Frasse terrain (UTM 32N). Checks the total volume against the analytic integral and that
// no particle lies below the terrain.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "stage_run.hpp"
#include "support.hpp"

namespace {

TEST(FillRealDem, GaussianMoundOnLaFrasse) {
  const auto folder = runout::test::temp_path("fill_real_dem");
  const auto dem = runout::test::data_path("frasse-kotropi-landslides/Frasse_Landslide_data.tif");
  const auto terrain = runout::test::run_terrain({{"dem", dem.string()}, {"tolerance_m", 1.0}}, folder / "terrain");
  const auto& extent = terrain.summary["figures"]["extent_m"];
  const double cx = 0.5 * (extent["min_x"].get<double>() + extent["max_x"].get<double>());
  const double cy = 0.5 * (extent["min_y"].get<double>() + extent["max_y"].get<double>());
  // Mound H exp(-r^2 / (2 s^2)), H = 25 m, s = 120 m, on a 10 m grid over +-400 m (3.33 s).
  constexpr double H = 25.0, s = 120.0, half = 400.0;
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 80;
  grid.cell_width = grid.cell_height = 10.0;
  grid.origin_x = cx - half;
  grid.origin_y = cy + half;
  runout::test::write_test_geotiff(folder / "thickness.tif", grid, 32632, [&](double x, double y) {
    return H * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * s * s));
  });
  // The raster's surface spans its cell centres, +-395 m: V = 2 pi s^2 H erf(395 / (s sqrt 2))^2.
  const double reach = half - 5.0;
  const double exact = 2.0 * std::numbers::pi * s * s * H * std::pow(std::erf(reach / (s * std::sqrt(2.0))), 2);
  const auto run = runout::test::run_fill(
      {{"terrain", (folder / "terrain" / "terrain.h5").string()}, {"thickness", (folder / "thickness.tif").string()}, {"dx_m", 5.0}},
      folder / "out");
  const double volume = run.summary["figures"]["volume_particles_m3"].get<double>();
  EXPECT_NEAR(volume, exact, 0.01 * exact) << "exact " << exact;
  EXPECT_NEAR(run.summary["figures"]["volume_difference_percent"].get<double>(), 0.0, 1.0);
  EXPECT_GT(run.particles.size(), 20000u);

  // No particle below the terrain (the terrain file, evaluated by the test's own sampler).
  const runout::test::TinSampler sampler(terrain.mesh);
  std::size_t below = 0;
  for (const auto& p : run.particles.position) {
    const auto ground = sampler.height_at(p[0] + run.particles.origin[0], p[1] + run.particles.origin[1]);
    ASSERT_TRUE(ground.has_value());
    below += p[2] < *ground - 1e-9;
  }
  EXPECT_EQ(below, 0u);
}

}  // namespace
