#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "runout/core/error.hpp"
#include "runout/terrain/nodata.hpp"

namespace {

using runout::terrain::fill_nodata_holes;
using runout::terrain::NodataPolicy;

runout::io::Raster plane_raster(int columns, int rows) {
  runout::io::Raster raster;
  raster.grid.columns = columns;
  raster.grid.rows = rows;
  raster.grid.origin_x = 0;
  raster.grid.origin_y = rows;
  raster.grid.cell_width = raster.grid.cell_height = 1;
  raster.values.resize(raster.grid.cell_count());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c)
      raster.values[raster.grid.index(c, r)] = static_cast<float>(100.0 + 2.0 * c - 3.0 * r);
  return raster;
}

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

TEST(NodataFill, HarmonicFillReproducesAPlaneExactly) {
  // A discrete harmonic function reproduces linear data: the filled values of a hole in a
  // plane must be the plane's own values (to the solver's 1e-4 m stopping threshold).
  auto raster = plane_raster(30, 20);
  const auto original = raster.values;
  for (int r = 5; r < 10; ++r)
    for (int c = 10; c < 16; ++c) raster.values[raster.grid.index(c, r)] = kNaN;  // 30 cells
  std::vector<std::uint8_t> region(raster.grid.cell_count(), 1), filled;
  const auto report = fill_nodata_holes(raster, region, NodataPolicy{}, filled, "dem 'x'");
  EXPECT_EQ(report.holes_filled, 1u);
  EXPECT_EQ(report.cells_filled, 30u);
  EXPECT_EQ(report.largest_hole_cells, 30u);
  for (std::size_t i = 0; i < original.size(); ++i) EXPECT_NEAR(raster.values[i], original[i], 2e-3);
  EXPECT_EQ(filled[raster.grid.index(12, 7)], 1);
  EXPECT_EQ(filled[raster.grid.index(0, 0)], 0);
}

TEST(NodataFill, HoleLargerThanTheLimitIsAnError) {
  auto raster = plane_raster(30, 20);
  for (int r = 0; r < 11; ++r)
    for (int c = 0; c < 11; ++c) raster.values[raster.grid.index(c, r)] = kNaN;  // 121 cells
  std::vector<std::uint8_t> region(raster.grid.cell_count(), 1), filled;
  try {
    fill_nodata_holes(raster, region, NodataPolicy{}, filled, "dem 'x.tif'");
    FAIL() << "no error";
  } catch (const runout::InputDataError& error) {
    EXPECT_NE(std::string(error.what()).find("dem 'x.tif': NoData hole of 121 cells"), std::string::npos) << error.what();
  }
  // Outside the region the same hole does not matter.
  std::vector<std::uint8_t> right_half(raster.grid.cell_count(), 0);
  for (int r = 0; r < 20; ++r)
    for (int c = 15; c < 30; ++c) right_half[raster.grid.index(c, r)] = 1;
  EXPECT_NO_THROW(fill_nodata_holes(raster, right_half, NodataPolicy{}, filled, "dem 'x.tif'"));
}

TEST(NodataFill, AllOrMostlyNodataIsAnError) {
  auto raster = plane_raster(10, 10);
  std::vector<std::uint8_t> region(raster.grid.cell_count(), 1), filled;
  for (auto& value : raster.values) value = kNaN;
  EXPECT_THROW(fill_nodata_holes(raster, region, NodataPolicy{}, filled, "dem"), runout::InputDataError);
  raster = plane_raster(10, 10);
  for (std::size_t i = 0; i < 60; ++i) raster.values[i] = kNaN;
  NodataPolicy policy;
  policy.max_hole_cells = 1000;
  try {
    fill_nodata_holes(raster, region, policy, filled, "dem 'y'");
    FAIL() << "no error";
  } catch (const runout::InputDataError& error) {
    EXPECT_NE(std::string(error.what()).find("60% of the cells are NoData"), std::string::npos) << error.what();
  }
}

}  // namespace
