// Terrain from contour lines alone: contour a DEM with GDAL, rebuild the terrain from the
// contours, and compare the rebuilt surface with the DEM.
//
// The bound: every TIN vertex lies on a contour and no triangle edge crosses a contour (they
// are constraints), so a triangle spans at most two adjacent levels z_k <= z_k+1 and the TIN
// inside it lies in [z_k, z_k+1]. A DEM cell in the band between those two contours also lies
// in [z_k, z_k+1] by continuity. Hence |TIN - DEM| <= the contour interval for every cell
// whose DEM height is within the contour range. Cells above the highest contour (the summit)
// and below the lowest are not bounded by the contours and are left out.

#include <gdal_alg.h>
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>

#include <cmath>
#include <fstream>
#include <iostream>

#include "runout/core/error.hpp"
#include "support.hpp"
#include "stage_run.hpp"

namespace {

using runout::io::GridGeometry;

constexpr double kX0 = 600000.0, kY0 = 5100000.0;
constexpr double kInterval = 10.0;  // [m]

double hill(double x, double y) {
  // Two Gaussian hills on a tilted plane [m].
  const double u = x - kX0, v = y - kY0;
  const double a = (u - 600) * (u - 600) + (v - 700) * (v - 700);
  const double b = (u - 1050) * (u - 1050) + (v - 450) * (v - 450);
  return 400.0 + 0.03 * u + 120.0 * std::exp(-a / (2 * 250.0 * 250.0)) + 60.0 * std::exp(-b / (2 * 150.0 * 150.0));
}

GridGeometry hill_grid() {
  GridGeometry grid;
  grid.columns = 300;
  grid.rows = 280;
  grid.cell_width = grid.cell_height = 5.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + grid.rows * grid.cell_height;
  return grid;
}

/// Contours the DEM at `interval` into a GeoPackage layer with field ELEV (GDAL's contour algorithm).
void write_contours(const std::filesystem::path& dem, const std::filesystem::path& output, double interval) {
  GDALDataset* raster = GDALDataset::Open(dem.c_str(), GDAL_OF_RASTER);
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GPKG");
  GDALDataset* vector = driver->Create(output.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRSpatialReference reference(*raster->GetSpatialRef());
  OGRLayer* layer = vector->CreateLayer("contours", &reference, wkbLineString, nullptr);
  OGRFieldDefn id("ID", OFTInteger);
  OGRFieldDefn elevation("ELEV", OFTReal);
  layer->CreateField(&id);
  layer->CreateField(&elevation);
  const std::string interval_option = "LEVEL_INTERVAL=" + std::to_string(interval);
  const char* options[] = {interval_option.c_str(), "ID_FIELD=0", "ELEV_FIELD=1", nullptr};
  ASSERT_EQ(GDALContourGenerateEx(raster->GetRasterBand(1), layer, options, nullptr, nullptr), CE_None);
  GDALClose(vector);
  GDALClose(raster);
}

TEST(TerrainContours, RebuiltFromContoursAloneWithinOneInterval) {
  const auto folder = runout::test::temp_path("contours_rebuild");
  const auto grid = hill_grid();
  runout::test::write_test_geotiff(folder / "dem.tif", grid, 32632, hill);
  write_contours(folder / "dem.tif", folder / "contours.gpkg", kInterval);
  const auto run = runout::test::run_terrain(
      {{"contours", (folder / "contours.gpkg").string()}, {"contour_elevation_field", "ELEV"}}, folder / "out");
  EXPECT_EQ(run.summary["crs"]["epsg"], 32632);
  EXPECT_GE(run.summary["inputs"]["contours"]["lines"].get<int>(), 10);  // levels 410 .. 570 m

  double lowest = INFINITY, highest = -INFINITY;
  for (const auto& v : run.mesh.vertices) {
    lowest = std::min(lowest, v[2]);
    highest = std::max(highest, v[2]);
  }
  const runout::test::TinSampler sampler(run.mesh);
  double max_error = 0.0, sum = 0.0;
  std::size_t cells = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      const double x = grid.centre_x(c), y = grid.centre_y(r);
      const double dem = static_cast<float>(hill(x, y));
      if (dem < lowest || dem > highest) continue;
      const auto tin = sampler.height_at(x, y);
      if (!tin) continue;
      max_error = std::max(max_error, std::abs(*tin - dem));
      sum += (*tin - dem) * (*tin - dem);
      ++cells;
    }
  const double rms = std::sqrt(sum / cells);
  std::cout << "contours-only TIN: " << run.mesh.triangles.size() << " triangles, " << cells
            << " cells compared, max error " << max_error << " m, RMS " << rms << " m (interval " << kInterval << " m)\n";
  EXPECT_GT(cells, grid.cell_count() / 2);
  EXPECT_LE(max_error, kInterval);
  // Half an interval everywhere would mean the contours had told us nothing.
  EXPECT_LT(rms, kInterval / 2);
}

TEST(TerrainContours, MissingElevationFieldIsAnInputError) {
  const auto folder = runout::test::temp_path("contours_field");
  runout::test::write_test_geotiff(folder / "dem.tif", hill_grid(), 32632, hill);
  write_contours(folder / "dem.tif", folder / "contours.gpkg", 20.0);
  try {
    runout::test::run_terrain({{"contours", (folder / "contours.gpkg").string()}, {"contour_elevation_field", "height"}},
                              folder / "out");
    FAIL() << "no error";
  } catch (const runout::InputDataError& error) {
    EXPECT_NE(std::string(error.what()).find("has no field 'height' (fields: ID, ELEV)"), std::string::npos) << error.what();
  }
  EXPECT_FALSE(std::filesystem::exists(folder / "out"));
}

TEST(TerrainContours, DemAndContoursTogetherKeepContoursAsEdges) {
  const auto folder = runout::test::temp_path("contours_with_dem");
  runout::test::write_test_geotiff(folder / "dem.tif", hill_grid(), 32632, hill);
  write_contours(folder / "dem.tif", folder / "contours.gpkg", 20.0);
  const auto run = runout::test::run_terrain({{"dem", (folder / "dem.tif").string()},
                                              {"contours", (folder / "contours.gpkg").string()},
                                              {"contour_elevation_field", "ELEV"},
                                              {"tolerance_m", 0.5}},
                                             folder / "out");
  EXPECT_LE(run.summary["figures"]["error"]["max_m"].get<double>(), 0.5);
  std::size_t contour_vertices = 0;
  for (const auto source : run.mesh.vertex_source) contour_vertices += source == 1;
  EXPECT_GT(contour_vertices, 100u);
}

}  // namespace
