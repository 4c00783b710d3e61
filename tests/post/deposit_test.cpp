// Deposit raster and runout metrics on synthetic particle sets whose answers are known by hand
//: volume conservation of the raster, a uniform layer, a block moved by a known vector.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "runout/post/deposit.hpp"

namespace {

using runout::post::Point3;

// Random particles on a 17 degree slope: the raster holds their volume (the issue asks for 1%;
// the area-weighted footprint sharing is exact, so the test asks for 1e-12).
TEST(DepositThickness, RasterVolumeEqualsParticleVolumeOnSlopingTerrain) {
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (const double cell : {1.0, 2.0, 3.7}) {
    std::vector<Point3> positions;
    std::vector<double> volume;
    double total = 0.0;
    for (int n = 0; n < 5000; ++n) {
      const double x = 1000.0 + 200.0 * unit(random), y = 5000.0 + 120.0 * unit(random);
      positions.push_back({x, y, 0.3 * x + 2.0 * unit(random)});
      volume.push_back(8.0 * (0.2 + unit(random)));  // truncated top-layer particles are smaller
      total += volume.back();
    }
    const auto grid = runout::post::grid_around(positions, 2.0, cell);
    double outside = -1.0;
    const auto thickness = runout::post::deposit_thickness(positions, volume, 2.0, grid, &outside);
    double raster = 0.0;
    for (const double t : thickness) raster += t * grid.cell_width * grid.cell_height;
    EXPECT_NEAR(raster, total, 1e-12 * total) << "cell " << cell;
    EXPECT_NEAR(outside, 0.0, 1e-9 * total);
  }
}

// Part of the footprint beyond the grid is reported, not lost.
TEST(DepositThickness, VolumeBeyondTheGridIsAccountedFor) {
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 10;
  grid.origin_x = 0.0;
  grid.origin_y = 10.0;
  const std::vector<Point3> positions = {{0.0, 5.0, 0.0}};  // half its 2 m footprint lies west of the grid
  double outside = 0.0;
  const auto thickness = runout::post::deposit_thickness(positions, {8.0}, 2.0, grid, &outside);
  double raster = 0.0;
  for (const double t : thickness) raster += t;
  EXPECT_NEAR(raster, 4.0, 1e-12);
  EXPECT_NEAR(outside, 4.0, 1e-12);
}

// A layer nz particles thick on the lattice (volume dx^3 each) is nz dx thick on cells of dx.
TEST(DepositThickness, UniformLayerHasItsThickness) {
  const double dx = 5.0;
  std::vector<Point3> positions;
  std::vector<double> volume;
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 30; ++i) {
        positions.push_back({(i + 0.5) * dx, (j + 0.5) * dx, (k + 0.5) * dx});
        volume.push_back(dx * dx * dx);
      }
  const auto grid = runout::post::grid_around(positions, dx, dx);
  const auto thickness = runout::post::deposit_thickness(positions, volume, dx, grid);
  // The cell over particle column (10, 10): its centre is at 52.5, 52.5.
  const int column = static_cast<int>((52.5 - grid.origin_x) / dx), row = static_cast<int>((grid.origin_y - 52.5) / dx);
  EXPECT_NEAR(thickness[grid.index(column, row)], 15.0, 1e-12);
}

// Two particles on one 10 m cell (footprints inside it) with values 1 and 3 and volumes 1 and
// 3: the volume-weighted mean is (1 + 9) / 4 = 2.5; a cell without particles is NaN.
TEST(DepositThickness, FieldRasterIsTheVolumeWeightedMean) {
  runout::io::GridGeometry grid;
  grid.columns = 2;
  grid.rows = 1;
  grid.cell_width = grid.cell_height = 10.0;
  grid.origin_x = 0.0;
  grid.origin_y = 10.0;
  const auto mean = runout::post::volume_weighted_mean({{3, 5, 0}, {6, 5, 0}}, {1.0, 3.0}, {1.0, 3.0}, 2.0, grid);
  EXPECT_NEAR(mean[0], 2.5, 1e-12);
  EXPECT_TRUE(std::isnan(mean[1]));
}

// A block of 3 x 3 x 2 particles (spacing 1 m) moved by (30, 40, -12) m.
//   L_M = |v| = sqrt(900 + 1600 + 144) = 51.4198 m; H_M = 12 m; atan(12 / 51.4198) = 13.136 deg.
//   Crown: the first highest start particle, (0.5, 0.5, 1.5). Toe: the end particle farthest in
//   plan from it, (32.5, 42.5, -11.5): plan distance sqrt(32^2 + 42^2) = 52.8015 m, drop
//   1.5 + 11.5 = 13 m, H/L = 0.246205.
/// Coefficient of variation of the thickness of a uniform layer of particles at spacing dx
/// (each of volume dx^3: thickness dx), every particle moved by up to `jitter` dx along x and y
/// (a deposit's disorder), on square cells of `cell` [m], over the cells at least 3 dx inside.
double layer_speckle(double dx, double cell, double jitter, unsigned seed) {
  std::mt19937 generator(seed);
  std::uniform_real_distribution<double> offset(-jitter * dx, jitter * dx);
  const int count = static_cast<int>(840.0 / dx);
  std::vector<runout::post::Point3> positions;
  for (int j = 0; j < count; ++j)
    for (int i = 0; i < count; ++i) positions.push_back({(i + 0.5) * dx + offset(generator), (j + 0.5) * dx + offset(generator), 0.0});
  const std::vector<double> volume(positions.size(), dx * dx * dx);
  const auto grid = runout::post::grid_around(positions, dx, cell);
  const auto thickness = runout::post::deposit_thickness(positions, volume, dx, grid);
  double sum = 0.0, squares = 0.0;
  int cells = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      const double x = grid.centre_x(c), y = grid.centre_y(r);
      if (x < 3 * dx || y < 3 * dx || x > count * dx - 3 * dx || y > count * dx - 3 * dx) continue;
      const double t = thickness[grid.index(c, r)];
      sum += t;
      squares += t * t;
      ++cells;
    }
  const double mean = sum / cells;
  return std::sqrt(std::max(0.0, squares / cells - mean * mean)) / mean;
}

// The speckle a raster cell finer than the particle spacing shows: particles at dx = 14 m on a
// 20 m DEM (the user's case), disordered by up to 0.25 dx. A cell at or above dx averages a
// footprint's worth of particles; below it, single footprints and the gaps between them show.
TEST(DepositThickness, CellsFinerThanTheParticleSpacingSpeckle) {
  constexpr double dx = 14.0;
  const double at_dem = layer_speckle(dx, 20.0, 0.25, 1), half_dem = layer_speckle(dx, 10.0, 0.25, 1),
               third_dem = layer_speckle(dx, 20.0 / 3.0, 0.25, 1), at_dx = layer_speckle(dx, dx, 0.25, 1);
  std::cout << "speckle (coefficient of variation) of a layer at dx 14 m, jitter 0.25 dx: cells 20 m " << at_dem << ", 14 m " << at_dx
            << ", 10 m " << half_dem << ", 6.67 m " << third_dem << "\n";
  EXPECT_LT(at_dem, half_dem);
  EXPECT_LT(half_dem, third_dem);
  // The rule the rasters use picks the smallest nesting cell at least dx: 20 m here.
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(20.0, dx), 20.0);
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(10.0, 20.0), 20.0) << "two DEM cells a side";
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(12.5, 5.0), 6.25);
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(24.53, 5.0), 24.53 / 4.0);
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(20.0, 5.0), 5.0) << "a DEM cell of exactly 4 dx";
  EXPECT_DOUBLE_EQ(runout::post::deposit_cell_size(5.0, 20.0), 20.0);
}

TEST(RunoutMetrics, BlockMovedByAKnownVector) {
  const Point3 shift = {30.0, 40.0, -12.0};
  std::vector<Point3> start, end;
  std::vector<double> mass;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        start.push_back({i + 0.5, j + 0.5, k + 0.5});
        end.push_back({i + 0.5 + shift[0], j + 0.5 + shift[1], k + 0.5 + shift[2]});
        mass.push_back(1000.0);
      }
  const auto m = runout::post::runout_metrics(start, end, mass);
  EXPECT_NEAR(m.largest_displacement, std::sqrt(2644.0), 1e-12);
  EXPECT_NEAR(m.largest_drop, 12.0, 1e-12);
  EXPECT_NEAR(m.equivalent_friction_angle_deg, std::atan(12.0 / std::sqrt(2644.0)) * 180.0 / std::numbers::pi, 1e-12);
  EXPECT_NEAR(m.centre_displacement, std::sqrt(2644.0), 1e-12);
  EXPECT_EQ(m.crown, (Point3{0.5, 0.5, 1.5}));
  EXPECT_EQ(m.toe, (Point3{32.5, 42.5, -11.5}));
  EXPECT_NEAR(m.fahrboeschung, 13.0 / std::sqrt(2788.0), 1e-12);
  EXPECT_NEAR(m.mass, 18000.0, 1e-9);
  // Only deposit particles can be the toe: without the far column the toe moves in.
  std::vector<char> in_deposit(start.size(), 1);
  for (std::size_t n = 0; n < start.size(); ++n)
    if (start[n][0] > 2.0 && start[n][1] > 2.0) in_deposit[n] = 0;
  const auto near = runout::post::runout_metrics(start, end, mass, in_deposit);
  EXPECT_LT(std::hypot(near.toe[0] - 0.5, near.toe[1] - 0.5), std::sqrt(2788.0));
}

}  // namespace
