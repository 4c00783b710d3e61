#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "runout/core/error.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "support.hpp"

namespace {

using runout::io::GridGeometry;

GridGeometry small_grid() {
  GridGeometry grid;
  grid.columns = 20;
  grid.rows = 10;
  grid.origin_x = 500000.0;
  grid.origin_y = 4000000.0;
  grid.cell_width = 5.0;
  grid.cell_height = 5.0;
  return grid;
}

TEST(RasterReader, ReadsAProjectedGeoTiffAsIs) {
  const auto folder = runout::test::temp_path("raster_projected");
  const auto grid = small_grid();
  runout::test::write_test_geotiff(
      folder / "dem.tif", grid, 32633, [](double x, double y) { return 0.01 * (x - 500000.0) + 0.02 * (y - 3999950.0); },
      [](double x, double) { return x < 500010.0; });
  runout::io::RasterProvenance report;
  const auto raster = runout::io::read_elevation_raster(folder / "dem.tif", "dem", {}, &report);
  EXPECT_FALSE(report.reprojected);
  EXPECT_EQ(report.epsg, 32633);
  EXPECT_EQ(raster.grid.columns, 20);
  EXPECT_DOUBLE_EQ(raster.grid.origin_y, 4000000.0);
  EXPECT_EQ(report.nodata_cells, 20u);  // two NoData columns of ten rows
  EXPECT_TRUE(std::isnan(raster.at(0, 0)));
  // Cell (5, 2): centre (500027.5, 3999987.5).
  EXPECT_NEAR(raster.at(5, 2), 0.01 * 27.5 + 0.02 * 37.5, 1e-5);
}

TEST(RasterReader, ReprojectsDegreesToTheUtmZoneOfTheCentre) {
  const auto folder = runout::test::temp_path("raster_geographic");
  GridGeometry grid;
  grid.columns = 40;
  grid.rows = 30;
  grid.origin_x = 114.0;  // Shenzhen: UTM zone 50N
  grid.origin_y = 22.7;
  grid.cell_width = grid.cell_height = 1.0 / 3600.0;
  runout::test::write_test_geotiff(folder / "dem.tif", grid, 4326, [](double, double) { return 100.0; });
  runout::io::RasterProvenance report;
  const auto raster = runout::io::read_elevation_raster(folder / "dem.tif", "dem", {}, &report);
  EXPECT_TRUE(report.reprojected);
  EXPECT_EQ(report.epsg, 32650);
  EXPECT_EQ(runout::io::utm_epsg_for(114.0, 22.7), 32650);
  EXPECT_EQ(runout::io::utm_epsg_for(-70.6, -33.4), 32719);  // Santiago: 19S
  // 1 arc-second is ~28.6 m east-west and ~30.8 m north-south at 22.7 deg N.
  EXPECT_GT(raster.grid.cell_width, 25.0);
  EXPECT_LT(raster.grid.cell_width, 35.0);
  EXPECT_EQ(report.footprint.size(), 32u);
  std::size_t valid = 0;
  for (float value : raster.values)
    if (!std::isnan(value)) {
      EXPECT_NEAR(value, 100.0, 1e-4);
      ++valid;
    }
  EXPECT_GT(valid, raster.values.size() / 2);
}

TEST(RasterReader, ClearErrorsForBadFiles) {
  const auto folder = runout::test::temp_path("raster_bad");
  std::ofstream(folder / "text.tif") << "this is not a raster\n";
  runout::test::write_test_geotiff(folder / "no_crs.tif", small_grid(), 0, [](double, double) { return 1.0; });
  const auto message = [](const std::filesystem::path& path) {
    try {
      runout::io::read_elevation_raster(path, "dem", {});
    } catch (const runout::InputDataError& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(folder / "missing.tif").find("missing.tif': file not found"), std::string::npos);
  EXPECT_NE(message(folder / "text.tif").find("text.tif': not a raster GDAL can read"), std::string::npos);
  EXPECT_NE(message(folder / "no_crs.tif").find("no_crs.tif': has no coordinate reference system"), std::string::npos);
}

}  // namespace
