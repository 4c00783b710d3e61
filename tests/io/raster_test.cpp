#include <gtest/gtest.h>

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <array>
#include <cmath>
#include <fstream>
#include <map>

#include "runout/core/error.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/polygons.hpp"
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

/// An ESRI ASCII grid of 4 x 3 cells of 20 m with no .prj, lower-left corner at (x0, y0).
std::filesystem::path write_ascii_grid(const std::filesystem::path& path, double x0, double y0) {
  std::ofstream(path) << "ncols 4\nnrows 3\nxllcorner " << x0 << "\nyllcorner " << y0
                      << "\ncellsize 20\nNODATA_value -9999\n1 2 3 4\n5 6 7 8\n9 10 11 12\n";
  return path;
}

// A grid in local coordinates without a CRS: refused with the option to give it, then read
// with the CRS assigned (the file itself untouched), and its eastings of 20-100 m, which lie
// at about 4.5 deg E, named as outside UTM 32N's area of use (6-12 deg E); a grid at eastings
// of 500 km is inside it and draws no warning.
TEST(RasterReader, AssignsACrsToAGridWithoutOneAndWarnsOutsideItsAreaOfUse) {
  const auto folder = runout::test::temp_path("raster_assign_crs");
  const auto local = write_ascii_grid(folder / "local.asc", 20.0, 20.0);
  try {
    runout::io::read_elevation_raster(local, "dem", {});
    ADD_FAILURE() << "a grid without a CRS was read";
  } catch (const runout::InputDataError& e) {
    EXPECT_NE(std::string(e.what()).find("has no coordinate reference system (give the stage's assign_crs"), std::string::npos) << e.what();
  }
  runout::io::RasterReadOptions options;
  options.assign_crs_wkt = runout::io::crs_wkt_from_user_input("EPSG:32632", "test");
  runout::io::RasterProvenance report;
  const auto raster = runout::io::read_elevation_raster(local, "dem", options, &report);
  EXPECT_TRUE(report.crs_assigned);
  EXPECT_FALSE(report.reprojected);
  EXPECT_EQ(report.epsg, 32632);
  EXPECT_TRUE(runout::io::same_crs(raster.crs_wkt, runout::io::crs_wkt_from_epsg(32632)));
  EXPECT_DOUBLE_EQ(raster.grid.origin_x, 20.0);
  EXPECT_DOUBLE_EQ(raster.grid.origin_y, 80.0);
  EXPECT_EQ(raster.at(3, 0), 4.0f);
  EXPECT_NE(report.area_of_use_warning.find("outside the area of use of 'WGS 84 / UTM zone 32N'"), std::string::npos)
      << report.area_of_use_warning;
  for (const auto& entry : std::filesystem::directory_iterator(folder))
    EXPECT_EQ(entry.path().filename(), "local.asc") << "nothing written beside the user's file";

  runout::io::RasterProvenance inside;
  runout::io::read_elevation_raster(write_ascii_grid(folder / "utm.asc", 500000.0, 5100000.0), "dem", options, &inside);
  EXPECT_TRUE(inside.area_of_use_warning.empty()) << inside.area_of_use_warning;
  // A grid that states its CRS keeps it: the GeoTIFF in UTM 33N stays in 33N.
  const auto grid = small_grid();
  runout::test::write_test_geotiff(folder / "dem.tif", grid, 32633, [](double, double) { return 1.0; });
  runout::io::RasterProvenance kept;
  runout::io::read_elevation_raster(folder / "dem.tif", "dem", options, &kept);
  EXPECT_FALSE(kept.crs_assigned);
  EXPECT_EQ(kept.epsg, 32633);
  EXPECT_THROW(runout::io::crs_wkt_from_user_input("EPSG:99999999", "assign_crs"), runout::ConfigError);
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


// The outline of a thresholded thickness raster, by hand: on 5 m cells, a ring of 3 x 3 cells
// 2 m thick around a thin centre (0.1 m, below the 1 m threshold) and, apart from it, one cell
// 4 m thick. Two polygons: the ring (8 cells, 200 m^2, 400 m^3, a hole) and the cell (25 m^2,
// 100 m^3); the thin cell is in neither.
TEST(ThresholdOutline, OnePolygonPerRegionWithItsAreaAndVolume) {
  const auto folder = runout::test::temp_path("threshold_outline");
  const GridGeometry grid = small_grid();
  std::vector<double> thickness(grid.cell_count(), 0.0);
  for (int r = 1; r <= 3; ++r)
    for (int c = 1; c <= 3; ++c) thickness[grid.index(c, r)] = 2.0;
  thickness[grid.index(2, 2)] = 0.1;
  thickness[grid.index(10, 5)] = 4.0;
  const auto path = folder / "outline.gpkg";
  std::string united;
  const std::size_t polygons = runout::io::write_threshold_outline(path, "GPKG", grid, runout::io::crs_wkt_from_epsg(32633), thickness, 1.0, &united);
  EXPECT_EQ(polygons, 2u);
  EXPECT_NEAR(runout::io::PolygonGeometry(united, "union").area(), 225.0, 1e-9);
  GDALAllRegister();
  GDALDataset* file = static_cast<GDALDataset*>(GDALOpenEx(path.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
  ASSERT_NE(file, nullptr);
  OGRLayer* layer = file->GetLayerByName("deposit");
  ASSERT_NE(layer, nullptr);
  std::map<long long, std::array<double, 4>> found;  // region -> threshold, area field, volume, geometry's area
  layer->ResetReading();
  while (OGRFeature* feature = layer->GetNextFeature()) {
    found[feature->GetFieldAsInteger64("region")] = {feature->GetFieldAsDouble("threshold_m"), feature->GetFieldAsDouble("area_m2"),
                                                     feature->GetFieldAsDouble("volume_m3"), feature->GetGeometryRef()->toPolygon()->get_Area()};
    if (feature->GetFieldAsInteger64("region") == 1) EXPECT_EQ(feature->GetGeometryRef()->toPolygon()->getNumInteriorRings(), 1);
    OGRFeature::DestroyFeature(feature);
  }
  GDALClose(file);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[1][0], 1.0);
  EXPECT_NEAR(found[1][1], 200.0, 1e-9);
  EXPECT_NEAR(found[1][2], 400.0, 1e-9);
  EXPECT_NEAR(found[1][3], 200.0, 1e-9);
  EXPECT_NEAR(found[2][1], 25.0, 1e-9);
  EXPECT_NEAR(found[2][2], 100.0, 1e-9);
}

}  // namespace
