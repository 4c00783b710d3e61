// Terrain stage on a real DEM in geographic degrees: La Frasse landslide (Vaud, Switzerland),
// 1 arc-second, EPSG:4326 (data/frasse-kotropi-landslides/SOURCE.txt, MIT licence).

#include <gdal_priv.h>
#include <gdal_utils.h>
#include <gtest/gtest.h>

#include <cmath>

#include "runout/io/crs.hpp"
#include "support.hpp"
#include "stage_run.hpp"

namespace {

/// The DEM warped by GDAL's own gdalwarp (bilinear, to `epsg`): the independent reference
/// the TIN must match within its tolerance.
runout::io::Raster warped_reference(const std::filesystem::path& source, int epsg) {
  runout::io::initialise_gdal();
  GDALDatasetH input = GDALOpen(source.c_str(), GA_ReadOnly);
  const std::string target = "EPSG:" + std::to_string(epsg);
  const char* arguments[] = {"-of", "MEM", "-r", "bilinear", "-ot", "Float32", "-dstnodata", "nan", "-t_srs", target.c_str(), nullptr};
  GDALWarpAppOptions* options = GDALWarpAppOptionsNew(const_cast<char**>(arguments), nullptr);
  GDALDatasetH output = GDALWarp("", nullptr, 1, &input, options, nullptr);
  GDALWarpAppOptionsFree(options);
  runout::io::Raster raster;
  double transform[6];
  GDALGetGeoTransform(output, transform);
  raster.grid.columns = GDALGetRasterXSize(output);
  raster.grid.rows = GDALGetRasterYSize(output);
  raster.grid.origin_x = transform[0];
  raster.grid.origin_y = transform[3];
  raster.grid.cell_width = transform[1];
  raster.grid.cell_height = -transform[5];
  raster.values.resize(raster.grid.cell_count());
  const CPLErr status = GDALRasterIO(GDALGetRasterBand(output, 1), GF_Read, 0, 0, raster.grid.columns, raster.grid.rows, raster.values.data(),
               raster.grid.columns, raster.grid.rows, GDT_Float32, 0, 0);
  EXPECT_EQ(status, CE_None);
  GDALClose(output);
  GDALClose(input);
  return raster;
}

TEST(TerrainRealDem, FrasseIsReprojectedToUtm32AndStaysWithinTolerance) {
  const auto dem = runout::test::data_path("frasse-kotropi-landslides/Frasse_Landslide_data.tif");
  const double tolerance = 1.0;
  const auto folder = runout::test::temp_path("real_dem_frasse");
  const auto run = runout::test::run_terrain({{"dem", dem.string()}, {"tolerance_m", tolerance}}, folder / "out");
  const auto& summary = run.summary;

  // Centre 7.038 E, 46.357 N lies in UTM zone 32N.
  EXPECT_EQ(summary["crs"]["epsg"], 32632);
  EXPECT_TRUE(summary["inputs"]["dem"]["reprojected"].get<bool>());
  EXPECT_FALSE(runout::io::describe_crs(run.mesh.crs_wkt).geographic);
  // Expected extent, by hand on the WGS 84 ellipsoid (a = 6378137 m, e^2 = 0.00669438) at the
  // centre latitude 46.357 N: the TIN spans the ring through the centres of the second-outermost
  // cells, 92 x 58 arc-seconds. One arc-second east = N cos(phi) / 206265 = 21.374 m, north =
  // M / 206265 = 30.877 m, so 1966.4 m x 1790.9 m. In UTM 32 the grid is turned by the meridian
  // convergence gamma = atan(tan(7.038 - 9 deg) sin(phi)) = -1.420 deg and scaled by k = 0.99988,
  // so the bounding box is (W cos g + H |sin g|) k = 2009.9 m by (H cos g + W |sin g|) k = 1838.8 m.
  const auto& extent = summary["figures"]["extent_m"];
  const double width = extent["max_x"].get<double>() - extent["min_x"].get<double>();
  const double height = extent["max_y"].get<double>() - extent["min_y"].get<double>();
  EXPECT_NEAR(width, 2009.9, 5.0);
  EXPECT_NEAR(height, 1838.8, 5.0);
  EXPECT_GT(extent["min_x"].get<double>(), 345000.0);  // easting of 7.02 E in zone 32 (central meridian 9 E)
  EXPECT_LT(extent["max_x"].get<double>(), 352000.0);
  EXPECT_NEAR(extent["min_y"].get<double>(), 5.1346e6, 2000.0);
  // Bilinear resampling never leaves the source's elevation range (gdalinfo: 828..1551 m).
  EXPECT_GE(summary["figures"]["elevation_m"]["min"].get<double>(), 828.0);
  EXPECT_LE(summary["figures"]["elevation_m"]["max"].get<double>(), 1551.0);

  // Every cell of GDAL's own warp that the TIN covers is within the tolerance.
  const auto reference = warped_reference(dem, 32632);
  const runout::test::TinSampler sampler(run.mesh);
  std::size_t compared = 0;
  double max_error = 0.0;
  for (int r = 0; r < reference.grid.rows; ++r)
    for (int c = 0; c < reference.grid.columns; ++c) {
      const float value = reference.at(c, r);
      if (std::isnan(value)) continue;
      const auto tin = sampler.height_at(reference.grid.centre_x(c), reference.grid.centre_y(r));
      if (!tin) continue;
      max_error = std::max(max_error, std::abs(*tin - value));
      ++compared;
    }
  EXPECT_GT(compared, 5000u);
  EXPECT_LE(max_error, tolerance + 1e-9);
  // The stage's own count (cell centres inside the footprint) agrees up to boundary cells.
  EXPECT_NEAR(summary["figures"]["error"]["cells_evaluated"].get<double>(), static_cast<double>(compared), 0.01 * compared);
  EXPECT_LT(run.mesh.vertices.size(), compared) << "a 1 m tolerance drops cells";
}

TEST(TerrainRealDem, KotropiTinyDemInZone43) {
  const auto dem = runout::test::data_path("frasse-kotropi-landslides/kotropi_Landslide_data.tif");
  const auto folder = runout::test::temp_path("real_dem_kotropi");
  const auto run = runout::test::run_terrain({{"dem", dem.string()}, {"tolerance_m", 0.5}}, folder / "out");
  EXPECT_EQ(run.summary["crs"]["epsg"], 32643);  // 76.89 E, 31.91 N
  EXPECT_GE(run.summary["figures"]["elevation_m"]["min"].get<double>(), 1308.0);
  EXPECT_LE(run.summary["figures"]["elevation_m"]["max"].get<double>(), 1614.0);
  EXPECT_LE(run.summary["figures"]["error"]["max_m"].get<double>(), 0.5);
}

}  // namespace
