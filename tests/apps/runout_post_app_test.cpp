// `runout post` through the real binary on a synthetic simulate output: a block of particles
// moved by a known vector. The deposit raster and the outline are read back with GDAL's and
// OGR's own readers, CRS included; bad inputs are one-line errors with exit code 2.

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "runout/io/particle_file.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vtk_writer.hpp"
#include "runout/simulate/solver_files.hpp"
#include "runout/sph/particles.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDx = 5.0;

std::string utm33_wkt() {
  OGRSpatialReference srs;
  srs.importFromEPSG(32633);
  char* text = nullptr;
  const char* options[] = {"FORMAT=WKT2_2019", nullptr};
  srs.exportToWkt(&text, options);
  std::string wkt(text);
  CPLFree(text);
  return wkt;
}

/// Lists the snapshots now in `run` in its snapshots.pvd, as simulate does for those it
/// published.
void write_collection(const fs::path& run) {
  std::vector<runout::io::CollectionEntry> entries;
  for (const auto& entry : fs::directory_iterator(run))
    if (entry.path().extension() == ".vtu") entries.push_back({0.0, entry.path().filename().string()});
  runout::io::write_pvd(run / "snapshots.pvd", entries);
}

/// A 10 x 8 x 2 block of particles (volume dx^3) at local (100, 200, 50), moved by `shift`;
/// writes the fill's particles.h5, final_particles.h5, energy.csv, an empty snapshots.pvd and
/// simulate.json.
fs::path write_run(const fs::path& folder, const std::array<double, 3>& shift, std::size_t drop_last = 0) {
  runout::ParticleSet start;
  start.origin = {500000.0, 4000000.0, 0.0};
  start.crs_wkt = utm33_wkt();
  start.lattice_spacing = kDx;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 10; ++i) {
        start.position.push_back({100.0 + (i + 0.5) * kDx, 200.0 + (j + 0.5) * kDx, 50.0 + (k + 0.5) * kDx});
        start.volume.push_back(kDx * kDx * kDx);
        start.mass.push_back(2000.0 * kDx * kDx * kDx);
        start.density.push_back(2000.0);
        start.material.push_back(0);
        start.stress.push_back({0, 0, 0, 0, 0, 0});
        start.pore_pressure.push_back(0.0);
      }
  runout::io::write_particles_hdf5(folder / "particles.h5", start, "test");
  runout::ParticleSet end = start;
  for (auto& x : end.position)
    for (int d = 0; d < 3; ++d) x[d] += shift[d];
  for (auto& u : end.pore_pressure) u = -5e4;
  for (std::size_t n = 0; n < drop_last; ++n) {
    end.position.pop_back();
    end.volume.pop_back();
    end.mass.pop_back();
    end.density.pop_back();
    end.material.pop_back();
    end.stress.pop_back();
    end.pore_pressure.pop_back();
  }
  const fs::path run = folder / "simulate";
  fs::create_directories(run);
  runout::io::write_particles_hdf5(run / "final_particles.h5", end, "test");
  std::ofstream(run / "energy.csv") << "time_s,kinetic_energy_J,max_speed_m_s\n0,0,0\n5,2.5e9,12\n10,1e8,3\n20,0,0\n";
  std::ofstream(run / "simulate.json") << json{{"stage", "simulate"}}.dump();
  write_collection(run);
  return run;
}

TEST(RunoutPostApp, MapsAndMeasuresAMovedBlock) {
  const auto folder = runout::test::temp_path("post_app_good");
  const fs::path run = write_run(folder, {60.0, 80.0, -20.0});
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "1", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "post.json"));
  for (const auto& file : summary["files"]) EXPECT_TRUE(fs::exists(file.get<std::string>())) << file;
  const auto& f = summary["figures"];
  // Every particle moved by (60, 80, -20): L_M = sqrt(3600 + 6400 + 400) = 101.98 m, H_M = 20 m.
  EXPECT_NEAR(f["L_M_m"].get<double>(), std::sqrt(10400.0), 1e-9);
  EXPECT_NEAR(f["H_M_m"].get<double>(), 20.0, 1e-9);
  EXPECT_NEAR(f["L_M_deposit_m"].get<double>(), std::sqrt(10400.0), 1e-9) << "one connected deposit";
  EXPECT_NEAR(f["main_deposit_share"].get<double>(), 1.0, 1e-12);
  EXPECT_NEAR(f["centre_displacement_m"].get<double>(), std::sqrt(10400.0), 1e-9);
  // The deposit: 10 x 8 columns of 2 particles, 50 x 40 m, 10 m thick; 2e4 m^3.
  EXPECT_NEAR(f["deposit"]["area_m2"].get<double>(), 2000.0, 1e-6);
  EXPECT_NEAR(f["deposit"]["volume_m3"].get<double>(), 20000.0, 1e-6 * 2e4);
  EXPECT_NEAR(f["deposit"]["max_thickness_m"].get<double>(), 10.0, 1e-9);
  EXPECT_EQ(f["deposit"]["outline_polygons"], 1);
  EXPECT_NEAR(f["peak_kinetic_energy"]["kinetic_energy_J"].get<double>(), 2.5e9, 1.0);
  EXPECT_NEAR(f["peak_speed"]["time_s"].get<double>(), 5.0, 1e-12);
  EXPECT_TRUE(f["rest"]["at_rest"].get<bool>()) << "E_k ends at 0";

  // A flow still moving at the end (46 m/s, 30% of its peak E_k) is said to be one.
  std::ofstream(run / "energy.csv") << "time_s,kinetic_energy_J,max_speed_m_s\n0,0,0\n5,2.5e9,12\n10,1e9,30\n20,7.5e8,46\n";
  const auto moving = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "1", "-o", (folder / "moving").string()});
  ASSERT_EQ(moving.exit_code, 0) << moving.errors;
  const auto rest = json::parse(std::ifstream(folder / "moving" / "post.json"))["figures"]["rest"];
  EXPECT_FALSE(rest["at_rest"].get<bool>());
  EXPECT_NEAR(rest["final_to_peak_kinetic_energy"].get<double>(), 0.3, 1e-12);
  EXPECT_EQ(rest["final_max_speed_m_s"].get<double>(), 46.0);
  EXPECT_NE(moving.errors.find("has not come to rest at t = 20 s"), std::string::npos) << moving.errors;

  // The GeoTIFF with GDAL's reader: CRS intact, volume = particle volume within 1%.
  GDALAllRegister();
  GDALDataset* raster = static_cast<GDALDataset*>(GDALOpen((folder / "out" / "deposit_thickness.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(raster, nullptr);
  OGRSpatialReference utm;
  utm.importFromEPSG(32633);
  ASSERT_NE(raster->GetSpatialRef(), nullptr);
  EXPECT_TRUE(raster->GetSpatialRef()->IsSame(&utm));
  double transform[6];
  raster->GetGeoTransform(transform);
  std::vector<float> cells(static_cast<std::size_t>(raster->GetRasterXSize()) * raster->GetRasterYSize());
  ASSERT_EQ(raster->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, raster->GetRasterXSize(), raster->GetRasterYSize(), cells.data(),
                                               raster->GetRasterXSize(), raster->GetRasterYSize(), GDT_Float32, 0, 0),
            CE_None);
  // NoData where no material lies, not a sheet of zeros; the volume over the rest.
  int has_nodata = 0;
  EXPECT_EQ(raster->GetRasterBand(1)->GetNoDataValue(&has_nodata), -9999.0);
  EXPECT_TRUE(has_nodata);
  double volume = 0.0;
  std::size_t empty = 0;
  for (const float t : cells) {
    if (t == -9999.0f) {
      ++empty;
      continue;
    }
    EXPECT_GT(t, 0.0f) << "a cell with material";
    volume += t * transform[1] * -transform[5];
  }
  EXPECT_NEAR(volume, 160.0 * kDx * kDx * kDx, 0.01 * 160.0 * kDx * kDx * kDx);
  EXPECT_GT(empty, 0u) << "the grid's margin around the deposit is NoData";
  // Provenance: the stage and the parameters that made the raster, as gdalinfo lists them.
  ASSERT_NE(raster->GetMetadataItem("stage"), nullptr);
  EXPECT_EQ(std::string(raster->GetMetadataItem("stage")), "post");
  ASSERT_NE(raster->GetMetadataItem("post.threshold_m"), nullptr);
  EXPECT_EQ(std::string(raster->GetMetadataItem("post.threshold_m")), "1.0");
  // World coordinates: the deposit's west edge is at 500000 + 100 + 60 m.
  EXPECT_LT(transform[0], 500160.0);
  EXPECT_GT(transform[0], 500160.0 - 3 * kDx);
  GDALClose(raster);
  // The per-particle fields: every particle moved by |shift|; their pore pressure is -5e4 Pa.
  GDALDataset* fields = static_cast<GDALDataset*>(GDALOpen((folder / "out" / "final_fields.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(fields, nullptr);
  ASSERT_EQ(fields->GetRasterCount(), 2);
  const int columns = fields->GetRasterXSize(), rows = fields->GetRasterYSize();
  std::vector<float> moved(static_cast<std::size_t>(columns) * rows), pore(moved.size());
  ASSERT_EQ(fields->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, columns, rows, moved.data(), columns, rows, GDT_Float32, 0, 0), CE_None);
  ASSERT_EQ(fields->GetRasterBand(2)->RasterIO(GF_Read, 0, 0, columns, rows, pore.data(), columns, rows, GDT_Float32, 0, 0), CE_None);
  int covered = 0;
  for (std::size_t k = 0; k < moved.size(); ++k)
    if (moved[k] != -9999.0f) {
      ++covered;
      EXPECT_NEAR(moved[k], std::sqrt(10400.0), 1e-3);
      EXPECT_NEAR(pore[k], -5e4, 1e-2);
    }
  EXPECT_EQ(covered, 80) << "the 10 x 8 deposit cells, NoData elsewhere";
  GDALClose(fields);

  // The outline with OGR: the GeoPackage in the working CRS (UTM 33N), the GeoJSON as RFC 7946
  // has it (WGS 84 longitude/latitude, no crs member). One 50 x 40 m rectangle with its fields.
  OGRSpatialReference wgs84;
  wgs84.SetWellKnownGeogCS("WGS84");
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  utm.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  for (const char* name : {"deposit_outline.geojson", "deposit_outline.gpkg"}) {
    const bool geojson = std::string(name).ends_with(".geojson");
    GDALDataset* vector = static_cast<GDALDataset*>(GDALOpenEx((folder / "out" / name).c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
    ASSERT_NE(vector, nullptr) << name;
    OGRLayer* layer = vector->GetLayer(0);
    ASSERT_NE(layer, nullptr);
    ASSERT_NE(layer->GetSpatialRef(), nullptr) << name;
    EXPECT_TRUE(layer->GetSpatialRef()->IsSame(geojson ? &wgs84 : &utm)) << name;
    EXPECT_EQ(layer->GetFeatureCount(), 1) << name;
    layer->ResetReading();
    OGRFeature* feature = layer->GetNextFeature();
    ASSERT_NE(feature, nullptr);
    OGRGeometry* outline = feature->GetGeometryRef()->clone();
    if (geojson) {
      const double longitude = outline->toPolygon()->getExteriorRing()->getX(0);
      EXPECT_GT(longitude, 14.0) << "degrees east, in UTM 33N's zone (12 to 18 deg)";
      EXPECT_LT(longitude, 16.0);
      outline->transformTo(&utm);
    }
    // Seven decimals of a degree are about a centimetre.
    EXPECT_NEAR(outline->toPolygon()->get_Area(), 2000.0, geojson ? 2.0 : 1e-6) << name;
    OGRGeometryFactory::destroyGeometry(outline);
    EXPECT_EQ(feature->GetFieldIndex("inside"), -1) << "no polygonize leftover";
    EXPECT_EQ(feature->GetFieldAsDouble("threshold_m"), 1.0) << name;
    EXPECT_NEAR(feature->GetFieldAsDouble("area_m2"), 2000.0, 1e-9) << name;
    EXPECT_NEAR(feature->GetFieldAsDouble("volume_m3"), 160.0 * kDx * kDx * kDx, 1e-6 * 2e4) << name;
    EXPECT_GT(feature->GetFieldAsDouble("max_thickness_m"), 1.0) << name;
    OGRFeature::DestroyFeature(feature);
    GDALClose(vector);
  }
}

// Against a reference raster on another grid (2.5 m cells): the moved block's deposit (50 x 40
// m, 10 m thick on 5 m cells) and a reference block 8 m thick shifted one cell (5 m) east. By
// hand: intersection 45 x 40 = 1800 m^2, union 55 x 40 = 2200, IoU 9/11; over the union the
// differences are 2 m (1800 m^2), 10 m (200) and -8 m (200): bias 4000 / 2200 = 1.818 m,
// RMSE sqrt(40000 / 2200) = 4.264 m.
TEST(RunoutPostApp, ComparesWithAReferenceRasterOnAnotherGrid) {
  const auto folder = runout::test::temp_path("post_app_reference");
  const fs::path run = write_run(folder, {60.0, 80.0, -20.0});
  runout::io::GridGeometry grid;
  grid.columns = 100;
  grid.rows = 80;
  grid.cell_width = grid.cell_height = 2.5;
  grid.origin_x = 500100.0;
  grid.origin_y = 4000400.0;
  runout::test::write_test_geotiff(folder / "reference.tif", grid, 32633, [](double x, double y) {
    return (x > 500165.0 && x < 500215.0 && y > 4000280.0 && y < 4000320.0) ? 8.0 : 0.0;
  });
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                "--threshold-m", "1", "--reference-raster", (folder / "reference.tif").string(),
                                                "--reference-label", "model B", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto c = json::parse(std::ifstream(folder / "out" / "post.json"))["figures"]["raster_comparison"];
  EXPECT_EQ(c["reference"]["label"], "model B");
  const auto& f = c["final"];
  EXPECT_NEAR(f["true_positive_m2"].get<double>(), 1800.0, 1e-6);
  EXPECT_NEAR(f["intersection_over_union"].get<double>(), 9.0 / 11.0, 1e-9);
  EXPECT_NEAR(f["critical_success_index"].get<double>(), 9.0 / 11.0, 1e-9);
  EXPECT_NEAR(f["thickness_bias_m"].get<double>(), 4000.0 / 2200.0, 1e-6);
  EXPECT_NEAR(f["thickness_rmse_m"].get<double>(), std::sqrt(40000.0 / 2200.0), 1e-6);
  EXPECT_NEAR(f["reference_volume_m3"].get<double>(), 2000.0 * 8.0, 1e-3);
  EXPECT_TRUE(c["max_over_time"].is_null()) << "the run left no snapshots";
  std::ifstream metrics(folder / "out" / "metrics.csv");
  const std::string table((std::istreambuf_iterator<char>(metrics)), std::istreambuf_iterator<char>());
  EXPECT_NE(table.find("reference_final_intersection_over_union,0.818"), std::string::npos) << table;
  // The reference's options without a reference are refused.
  const auto orphan = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                "--reference-label", "model B", "-o", (folder / "orphan").string()});
  EXPECT_EQ(orphan.exit_code, 2);
  EXPECT_NE(orphan.errors.find("/reference_label: given without reference_raster"), std::string::npos) << orphan.errors;
}

// The upper layer of the moved block left the simulated domain (flagged departed, frozen 1 km
// away): it is in no raster and no figure, and post.json counts it.
TEST(RunoutPostApp, LeavesOutParticlesThatLeftTheDomain) {
  const auto folder = runout::test::temp_path("post_app_departed");
  const fs::path run = write_run(folder, {60.0, 80.0, -20.0});
  auto end = runout::io::read_particles_hdf5(run / "final_particles.h5");
  end.departed.assign(end.size(), 0);
  for (std::size_t n = 80; n < end.size(); ++n) {
    end.departed[n] = 1;
    end.position[n][0] += 1000.0;
  }
  runout::io::write_particles_hdf5(run / "final_particles.h5", end, "test");
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                "--threshold-m", "1", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto f = json::parse(std::ifstream(folder / "out" / "post.json"))["figures"];
  EXPECT_EQ(f["departed"]["particles"], 80);
  EXPECT_NEAR(f["departed"]["volume_m3"].get<double>(), 80.0 * kDx * kDx * kDx, 1e-9);
  // What stayed: one layer of 10 x 8 particles moved by (60, 80, -20), 5 m thick.
  EXPECT_NEAR(f["L_M_m"].get<double>(), std::sqrt(10400.0), 1e-9);
  EXPECT_NEAR(f["deposit"]["volume_m3"].get<double>(), 80.0 * kDx * kDx * kDx, 1e-6);
  EXPECT_NEAR(f["deposit"]["max_thickness_m"].get<double>(), kDx, 1e-9);
  EXPECT_NEAR(f["volume_m3"]["particles"].get<double>(), 80.0 * kDx * kDx * kDx, 1e-9);
  EXPECT_NE(result.errors.find("left the simulated domain"), std::string::npos) << result.errors;
}

// With the terrain stage's files given (terrain.h5, and terrain_tin.tif on a 12.5 m DEM
// lattice), the rasters nest in the DEM's cells (12.5 / 2 m, the smallest division at least
// dx = 5 m); the VTK image data holds the GeoTIFF's values; the XDMF, the map and the E_k plot exist.
TEST(RunoutPostApp, RastersNestInTheDemGridAndParaViewFilesMatchThem) {
  const auto folder = runout::test::temp_path("post_app_dem_grid");
  const fs::path run = write_run(folder, {60.0, 80.0, -20.0});
  // A plane falling 0.2 m per m to the north under the block, 600 m square.
  fs::create_directories(folder / "terrain");
  runout::TriangleMesh mesh;
  mesh.origin = {500000.0, 4000000.0, 0.0};
  mesh.crs_wkt = utm33_wkt();
  for (const auto& [x, y] : std::vector<std::array<double, 2>>{{0, 0}, {600, 0}, {600, 600}, {0, 600}}) mesh.vertices.push_back({x, y, 200.0 - 0.2 * y});
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  runout::io::write_terrain_hdf5(folder / "terrain" / "terrain.h5", mesh, "test");
  runout::io::GridGeometry dem;
  dem.columns = dem.rows = 48;
  dem.cell_width = dem.cell_height = 12.5;
  dem.origin_x = 500000.0 + 3.1;  // a lattice not aligned to whole metres
  dem.origin_y = 4000600.0 - 1.7;
  std::vector<float> z(dem.cell_count());
  for (int r = 0; r < dem.rows; ++r)
    for (int c = 0; c < dem.columns; ++c) z[dem.index(c, r)] = static_cast<float>(200.0 - 0.2 * (dem.centre_y(r) - 4000000.0));
  runout::io::write_geotiff(folder / "terrain" / "terrain_tin.tif", dem, utm33_wkt(), {&z}, {"elevation"});
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                "--terrain", (folder / "terrain" / "terrain.h5").string(), "--raster-grid",
                                                (folder / "terrain" / "terrain_tin.tif").string(), "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "post.json"));
  const double cell = summary["grid"]["cell_m"].get<double>();
  EXPECT_NEAR(cell, 12.5 / 2.0, 1e-12);
  const double columns_off = (summary["grid"]["west_m"].get<double>() - dem.origin_x) / cell;
  const double rows_off = (dem.origin_y - summary["grid"]["north_m"].get<double>()) / cell;
  EXPECT_NEAR(columns_off, std::round(columns_off), 1e-6) << "the west edge is on the DEM's lattice";
  EXPECT_NEAR(rows_off, std::round(rows_off), 1e-6) << "the north edge is on the DEM's lattice";
  // The deposit's volume survives the finer lattice (the footprint sharing is exact).
  EXPECT_NEAR(summary["figures"]["volume_m3"]["raster"].get<double>(), 160.0 * kDx * kDx * kDx, 1e-6 * 2e4);

  const runout::io::Raster tif = runout::io::read_elevation_raster(folder / "out" / "deposit_thickness.tif", "test", {});
  const auto vti = runout::io::read_image_field_vti(folder / "out" / "deposit.vti", "deposit_thickness_m");
  ASSERT_EQ(vti.values.size(), tif.values.size());
  EXPECT_NEAR(vti.grid.origin_x, tif.grid.origin_x, 1e-6);
  EXPECT_NEAR(vti.grid.origin_y, tif.grid.origin_y, 1e-6);
  // The GeoTIFF's NoData (no material) is the image's 0: ParaView thresholds at a thickness.
  for (std::size_t k = 0; k < tif.values.size(); ++k) EXPECT_NEAR(vti.values[k], tif.is_nodata(k) ? 0.0f : tif.values[k], 1e-5) << k;
  const auto elevation = runout::io::read_image_field_vti(folder / "out" / "deposit.vti", "terrain_elevation_m");
  EXPECT_NEAR(elevation.values[0], 200.0 - 0.2 * (elevation.grid.centre_y(0) - 4000000.0), 1e-4) << "the TIN under the raster";

  std::ifstream xmf(folder / "out" / "particles.xmf");
  const std::string xml((std::istreambuf_iterator<char>(xmf)), std::istreambuf_iterator<char>());
  EXPECT_NE(xml.find("../simulate/final_particles.h5:/position"), std::string::npos) << "paths relative to the .xmf";
  EXPECT_NE(xml.find("../particles.h5:/stress"), std::string::npos);
  for (const char* png : {"deposit_map.png", "kinetic_energy.png"}) {
    std::ifstream file(folder / "out" / png, std::ios::binary);
    char magic[8] = {};
    file.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
  }
}

/// A GeoJSON rectangle in UTM 33N world coordinates (or in `crs`).
fs::path write_rectangle(const fs::path& path, double x0, double y0, double x1, double y1, const std::string& crs = "EPSG:32633") {
  const json rectangle = {{"type", "FeatureCollection"},
                          {"crs", {{"type", "name"}, {"properties", {{"name", crs}}}}},
                          {"features",
                           {{{"type", "Feature"},
                             {"properties", json::object()},
                             {"geometry", {{"type", "Polygon"}, {"coordinates", {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}}}}}}}}}};
  std::ofstream(path) << rectangle.dump();
  return path;
}

// The deposit (world x 500160-500210, y 4000280-4000320) against a surveyed rectangle of the
// same size 10 m further east: TP 40 x 40, union 60 x 40, IoU = CSI = 2/3, precision = recall =
// 0.8, Hausdorff distance 10 m (the mean distance is checked on squares in compare_test.cpp).
TEST(RunoutPostApp, ComparesWithASurveyedOutline) {
  const auto folder = runout::test::temp_path("post_app_compare");
  const fs::path run = write_run(folder, {60.0, 80.0, -20.0});
  const fs::path surveyed = write_rectangle(folder / "surveyed.geojson", 500170.0, 4000280.0, 500220.0, 4000320.0);
  const auto result = runout::test::run_runout(
      {"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "1", "--surveyed-outline", surveyed.string(), "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "post.json"));
  const auto& c = summary["figures"]["comparison"];
  EXPECT_NEAR(c["simulated_area_m2"].get<double>(), 2000.0, 1e-6);
  EXPECT_NEAR(c["surveyed_area_m2"].get<double>(), 2000.0, 1e-6);
  EXPECT_NEAR(c["true_positive_m2"].get<double>(), 1600.0, 1e-6);
  EXPECT_NEAR(c["intersection_over_union"].get<double>(), 1600.0 / 2400.0, 1e-12);
  EXPECT_NEAR(c["critical_success_index"].get<double>(), 1600.0 / 2400.0, 1e-12);
  EXPECT_NEAR(c["precision"].get<double>(), 0.8, 1e-12);
  EXPECT_NEAR(c["recall"].get<double>(), 0.8, 1e-12);
  EXPECT_NEAR(c["hausdorff_distance_m"].get<double>(), 10.0, 1e-9);
  EXPECT_TRUE(c["distance_to_perfect_classification"].is_null()) << "no terrain, no study area";

  // The same rectangle in a GeoPackage layer that states no CRS: refused until assign_crs
  // gives it one, and then the same comparison, with the legend naming what surveyed_label says.
  GDALAllRegister();
  const fs::path bare = folder / "no_crs.gpkg";
  {
    GDALDataset* vector = GetGDALDriverManager()->GetDriverByName("GPKG")->Create(bare.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
    ASSERT_NE(vector, nullptr);
    OGRLayer* layer = vector->CreateLayer("survey_2015", nullptr, wkbPolygon, nullptr);
    ASSERT_NE(layer, nullptr);
    OGRFeature* feature = OGRFeature::CreateFeature(layer->GetLayerDefn());
    OGRPolygon polygon;
    OGRLinearRing ring;
    for (const auto& [x, y] : std::vector<std::array<double, 2>>{{500170, 4000280}, {500220, 4000280}, {500220, 4000320}, {500170, 4000320}, {500170, 4000280}})
      ring.addPoint(x, y);
    polygon.addRing(&ring);
    feature->SetGeometry(&polygon);
    ASSERT_EQ(layer->CreateFeature(feature), OGRERR_NONE);
    OGRFeature::DestroyFeature(feature);
    GDALClose(vector);
  }
  const std::vector<std::string> arguments = {"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                              "--threshold-m", "1", "--surveyed-outline", bare.string()};
  auto refused = arguments;
  refused.insert(refused.end(), {"-o", (folder / "refused").string()});
  runout::test::expect_input_error(refused, {"no_crs.gpkg", "has no coordinate reference system (give the stage's assign_crs"}, folder / "refused");
  auto assigned = arguments;
  assigned.insert(assigned.end(), {"--assign-crs", "EPSG:32633", "-o", (folder / "assigned").string()});
  const auto with_crs = runout::test::run_runout(assigned);
  ASSERT_EQ(with_crs.exit_code, 0) << with_crs.errors;
  const auto again = json::parse(std::ifstream(folder / "assigned" / "post.json"))["figures"]["comparison"];
  EXPECT_NEAR(again["intersection_over_union"].get<double>(), 1600.0 / 2400.0, 1e-12);
  EXPECT_EQ(again["surveyed_outline"]["label"], "survey_2015") << "the layer's name when no surveyed_label is given";
}

// Maximum over time from the snapshots: the block at rest at the start and on its way (half
// the shift, moving at 10 m/s): the largest thickness is the block's 10 m everywhere it went,
// the largest speed 10 m/s where it passed at the second snapshot.
TEST(RunoutPostApp, MaximumOverTimeRastersFromTheSnapshots) {
  const auto folder = runout::test::temp_path("post_app_over_time");
  const std::array<double, 3> shift = {60.0, 80.0, -20.0};
  const fs::path run = write_run(folder, shift);
  const auto start = runout::io::read_particles_hdf5(folder / "particles.h5");
  // Snapshots at 0, 5 s (halfway) and 20 s (the end of energy.csv, at rest); the last carries a
  // field a constitutive model derives.
  for (int k = 0; k < 3; ++k) {
    runout::sph::Particles particles;
    for (std::size_t n = 0; n < start.size(); ++n) {
      runout::sph::Vec3 x = start.position[n];
      for (int d = 0; d < 3; ++d) x[d] += std::min(0.5 * k, 1.0) * shift[d];
      // Halfway the particles are thinned to 0.8 of their density (mass over density 1.25 times
      // their volume): the rasters keep the fill's volumes, post.json reports the 25%.
      particles.add_soil(x, start.mass[n], (k == 1 ? 0.8 : 1.0) * start.density[n], runout::material::Matrix3::Zero(), 0);
      if (k == 1) particles.velocity.back() = {6.0, 8.0, 0.0};
    }
    std::vector<runout::io::PointScalars> derived;
    if (k == 2) {
      derived.emplace_back("tan_psi", std::vector<double>(particles.size(), 0.25));
      std::vector<double> ramp(particles.size());  // 0, 1, ..., N - 1: known quantiles
      for (std::size_t n = 0; n < ramp.size(); ++n) ramp[n] = static_cast<double>(n);
      derived.emplace_back("ramp", ramp);
    }
    runout::simulate::write_solver_particles_vtu(run / ("snapshot_000" + std::to_string(k) + ".vtu"), particles, start.origin,
                                           k == 2 ? 20.0 : 5.0 * k, {}, false, derived);
  }
  write_collection(run);
  // A snapshot the run did not publish (an earlier, longer run's, say) is not read: its
  // particles are much faster than any of the run's.
  {
    runout::sph::Particles fast;
    for (std::size_t n = 0; n < start.size(); ++n) {
      fast.add_soil(start.position[n], start.mass[n], start.density[n], runout::material::Matrix3::Zero(), 0);
      fast.velocity.back() = {300.0, 0.0, 0.0};
    }
    runout::simulate::write_solver_particles_vtu(run / "snapshot_0009.vtu", fast, start.origin, 90.0, {}, false, {});
  }
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "1", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "post.json"));
  const auto& over = summary["figures"]["over_time"];
  EXPECT_EQ(over["snapshots"], 3);
  EXPECT_NEAR(over["max_thickness_m"].get<double>(), 10.0, 1e-9);
  EXPECT_NEAR(over["max_cell_speed_m_s"].get<double>(), 10.0, 1e-9);
  const auto& inflation = summary["figures"]["volume_m3"]["mass_over_density_inflation"];
  EXPECT_NEAR(inflation["largest_over_snapshots"].get<double>(), 0.25, 1e-12);
  EXPECT_NEAR(inflation["largest_at_time_s"].get<double>(), 5.0, 1e-12);
  EXPECT_NEAR(inflation["end"].get<double>(), 0.0, 1e-12);
  GDALAllRegister();
  for (const char* name : {"max_thickness.tif", "max_speed.tif"}) {
    GDALDataset* raster = static_cast<GDALDataset*>(GDALOpen((folder / "out" / name).c_str(), GA_ReadOnly));
    ASSERT_NE(raster, nullptr) << name;
    // Three footprints of 50 x 40 m (start, halfway, end) of 10 m, overlapping: the area
    // covered at 10 m is their union; the start block lies at world x 500100-500150.
    double transform[6];
    raster->GetGeoTransform(transform);
    EXPECT_LE(transform[0], 500100.0) << name << ": the grid covers the start too";
    GDALClose(raster);
  }
  // The derived field of the end snapshot as a band of final_fields.tif: 0.25 on the deposit.
  const auto& bands = summary["figures"]["final_field_bands"];
  const auto found = std::find(bands.begin(), bands.end(), "tan_psi");
  ASSERT_NE(found, bands.end()) << bands.dump();
  GDALDataset* fields = static_cast<GDALDataset*>(GDALOpen((folder / "out" / "final_fields.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(fields, nullptr);
  GDALRasterBand* band = fields->GetRasterBand(static_cast<int>(found - bands.begin()) + 1);
  EXPECT_NE(std::string(band->GetDescription()).find("tan_psi"), std::string::npos);
  const int columns = fields->GetRasterXSize(), rows = fields->GetRasterYSize();
  std::vector<float> values(static_cast<std::size_t>(columns) * rows);
  ASSERT_EQ(band->RasterIO(GF_Read, 0, 0, columns, rows, values.data(), columns, rows, GDT_Float32, 0, 0), CE_None);
  int covered = 0;
  for (const float v : values)
    if (v != -9999.0f) {
      ++covered;
      EXPECT_NEAR(v, 0.25, 1e-6);
    }
  EXPECT_EQ(covered, 80);
  GDALClose(fields);

  // field_statistics.csv: every snapshot's fields over the particles. The speed is 10 m/s for
  // all at 5 s; the ramp 0 .. N - 1 at 20 s has mean (N - 1) / 2 and nearest-rank quantiles
  // round(q (N - 1)).
  std::ifstream statistics(folder / "out" / "field_statistics.csv");
  std::string line;
  std::getline(statistics, line);
  EXPECT_EQ(line, "time_s,field,particles,mean,min,p10,p50,p90,max");
  std::map<std::string, std::vector<double>> statistics_rows;  // "time field" -> particles, mean, min, p10, p50, p90, max
  while (std::getline(statistics, line)) {
    std::stringstream fields_of(line);
    std::string time, name, cell;
    std::getline(fields_of, time, ',');
    std::getline(fields_of, name, ',');
    std::vector<double> numbers;
    while (std::getline(fields_of, cell, ',')) numbers.push_back(std::stod(cell));
    statistics_rows[time + " " + name] = numbers;
  }
  const double n = static_cast<double>(start.size());
  ASSERT_TRUE(statistics_rows.count("5 speed_m_s"));
  EXPECT_EQ(statistics_rows["5 speed_m_s"], (std::vector<double>{n, 10, 10, 10, 10, 10, 10}));
  ASSERT_TRUE(statistics_rows.count("20 ramp"));
  EXPECT_EQ(statistics_rows["20 ramp"],
            (std::vector<double>{n, (n - 1) / 2, 0, std::round(0.1 * (n - 1)), std::round(0.5 * (n - 1)), std::round(0.9 * (n - 1)), n - 1}));
  EXPECT_FALSE(statistics_rows.count("0 ramp")) << "the ramp is a field of the last snapshot only";

  // Hazard intensity, by hand: halfway the block moves at 10 m/s at 0.8 x 2000 kg/m^3, so its
  // peak pressure rho v^2 is 1600 x 100 = 160 kPa and its h v 10 m x 10 m/s = 100 m^2/s; at rest
  // at the start and the end, 0. The debris-flow criterion (thicker than 1 m and faster than
  // 1 m/s at once) makes the halfway footprint high and the rest of the affected area medium.
  const auto& intensity = summary["figures"]["intensity"];
  ASSERT_TRUE(intensity.is_object()) << summary["figures"].dump();
  EXPECT_NEAR(intensity["max_pressure_kpa"].get<double>(), 160.0, 1e-9);
  EXPECT_NEAR(intensity["max_momentum_m2_s"].get<double>(), 100.0, 1e-9);
  const auto value_at = [&](const fs::path& path, double x, double y) {
    GDALDataset* raster = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
    EXPECT_NE(raster, nullptr) << path;
    double transform[6];
    raster->GetGeoTransform(transform);
    float value = NAN;
    const int column = static_cast<int>((x - transform[0]) / transform[1]), row = static_cast<int>((y - transform[3]) / transform[5]);
    EXPECT_EQ(raster->GetRasterBand(1)->RasterIO(GF_Read, column, row, 1, 1, &value, 1, 1, GDT_Float32, 0, 0), CE_None);
    GDALClose(raster);
    return value;
  };
  const double start_x = 500125.0, start_y = 4000220.0, halfway_x = start_x + 30.0, halfway_y = start_y + 40.0;
  EXPECT_NEAR(value_at(folder / "out" / "max_pressure.tif", halfway_x, halfway_y), 160.0, 1e-3);
  EXPECT_EQ(value_at(folder / "out" / "max_pressure.tif", start_x, start_y), 0.0f);
  EXPECT_EQ(value_at(folder / "out" / "intensity.tif", halfway_x, halfway_y), 3.0f);
  EXPECT_EQ(value_at(folder / "out" / "intensity.tif", start_x, start_y), 2.0f);
  EXPECT_GT(intensity["area_m2"]["high"].get<double>(), 0.0);
  EXPECT_EQ(intensity["area_m2"]["low"].get<double>(), 0.0) << "the debris-flow scheme has no low class";
  EXPECT_TRUE(fs::exists(folder / "out" / "intensity_map.png"));
  // As GIS tools read them: each band's unit type from its description, and the program that wrote it.
  GDALAllRegister();
  for (const auto& [name, unit] : std::vector<std::pair<std::string, std::string>>{
           {"deposit_thickness.tif", "m"}, {"max_speed.tif", "m/s"}, {"max_pressure.tif", "kPa"}, {"max_momentum.tif", "m^2/s"}}) {
    GDALDataset* raster = static_cast<GDALDataset*>(GDALOpen((folder / "out" / name).c_str(), GA_ReadOnly));
    ASSERT_NE(raster, nullptr) << name;
    EXPECT_EQ(std::string(raster->GetRasterBand(1)->GetUnitType()), unit) << name;
    const char* software = raster->GetMetadataItem("TIFFTAG_SOFTWARE");
    ASSERT_NE(software, nullptr) << name;
    EXPECT_EQ(std::string(software).rfind("runout ", 0), 0u) << software;
    GDALClose(raster);
  }
  // By pressure (Swiss avalanche bounds 3 and 30 kPa): 160 kPa is high, the resting block low.
  const auto by_pressure = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                     "--threshold-m", "1", "--intensity-scheme", "pressure", "-o", (folder / "pressure").string()});
  ASSERT_EQ(by_pressure.exit_code, 0) << by_pressure.errors;
  EXPECT_EQ(value_at(folder / "pressure" / "intensity.tif", halfway_x, halfway_y), 3.0f);
  EXPECT_EQ(value_at(folder / "pressure" / "intensity.tif", start_x, start_y), 1.0f);
}

TEST(RunoutPostApp, BadInputsGiveOneLineErrors) {
  const auto folder = runout::test::temp_path("post_app_bad");
  const fs::path run = write_run(folder, {10.0, 0.0, -1.0});
  const auto out = folder / "out";
  const auto expect = [&](const std::vector<std::string>& arguments, const std::vector<std::string>& fragments) {
    runout::test::expect_input_error(arguments, fragments, out);
  };
  expect({"post", "--simulate", (folder / "nowhere").string(), "--particles", (folder / "particles.h5").string(), "-o", out.string()}, {"nowhere", "not a folder"});
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "0", "-o", out.string()}, {"threshold_m"});
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "-1", "-o", out.string()}, {"threshold_m"});
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--threshold-m", "50", "-o", out.string()}, {"no cell", "threshold_m = 50", "10 m"});
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--surveyed-outline", (folder / "no_outline.gpkg").string(), "-o", out.string()},
         {"no_outline.gpkg"});
  const fs::path unknown = write_rectangle(folder / "unknown_crs.geojson", 0, 0, 10, 10, "EPSG:999999");
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--surveyed-outline", unknown.string(), "-o", out.string()}, {"unknown_crs.geojson"});
  fs::remove(run / "energy.csv");
  expect({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "-o", out.string()}, {"energy.csv"});
  const auto other = runout::test::temp_path("post_app_other");
  const fs::path short_run = write_run(other, {10.0, 0.0, -1.0}, 3);
  expect({"post", "--simulate", short_run.string(), "--particles", (other / "particles.h5").string(), "-o", out.string()}, {"not from the scene", "157 against 160"});
  fs::remove(short_run / "simulate.json");
  expect({"post", "--simulate", short_run.string(), "--particles", (other / "particles.h5").string(), "-o", out.string()}, {"no simulate.json"});
}

}  // namespace

namespace {

// A path profile along the block's run (x, at the block's centre line) over a plane falling
// 0.2 m per m along x: the release's top is the first station on the start block (local x
// 102.5, s = 50 m), the runout point the last on the deposit (x 207.5, s = 155 m), and on a
// plane the travel angle between them is the plane's own, atan(0.2) = 11.31 deg, the drop
// 0.2 x 105 = 21 m.
TEST(RunoutPostApp, APathProfileGivesTheRunoutPointAndTheTravelAngle) {
  const auto folder = runout::test::temp_path("post_app_path");
  const fs::path run = write_run(folder, {60.0, 0.0, -20.0});
  const auto terrain = runout::test::grid_mesh(0.0, 0.0, 40, 40, 10.0, [](double x, double) { return 100.0 - 0.2 * x; },
                                               {500000.0, 4000000.0, 0.0}, 32633);
  runout::io::write_terrain_hdf5(folder / "terrain.h5", terrain, "test");
  std::ofstream(folder / "path.geojson") << R"({"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32633"}},)"
                                         << R"("features":[{"type":"Feature","properties":{},"geometry":{"type":"LineString",)"
                                         << R"("coordinates":[[500052.5,4000220],[500152.5,4000220],[500302.5,4000220]]}}]})";
  const auto result = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                "--terrain", (folder / "terrain.h5").string(), "--path", (folder / "path.geojson").string(),
                                                "--threshold-m", "1", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto path = json::parse(std::ifstream(folder / "out" / "post.json"))["figures"]["path"];
  ASSERT_TRUE(path.is_object());
  EXPECT_NEAR(path["length_m"].get<double>(), 250.0, 1e-9);
  EXPECT_NEAR(path["s_release_top_m"].get<double>(), 50.0, 1e-9);
  EXPECT_NEAR(path["s_runout_m"].get<double>(), 155.0, 1e-9);
  EXPECT_NEAR(path["drop_m"].get<double>(), 21.0, 1e-6);
  EXPECT_NEAR(path["travel_angle_deg"].get<double>(), std::atan(0.2) * 180.0 / M_PI, 1e-6);
  EXPECT_EQ(path["runout_from"], "deposit thickness") << "the run left no snapshots";
  // The table: a station every 5 m (the deposit's cell), the deposit's 10 m on the block.
  std::ifstream table(folder / "out" / "path_profile.csv");
  std::string line;
  std::getline(table, line);
  EXPECT_EQ(line.rfind("s_m,x,y,terrain_m,release_thickness_m,deposit_thickness_m,", 0), 0u) << line;
  std::size_t rows = 0;
  while (std::getline(table, line)) ++rows;
  EXPECT_EQ(rows, 51u);
  EXPECT_TRUE(fs::exists(folder / "out" / "path_profile.png"));
  // With a reference raster (5 m over local x 160-230), its runout point along the path too: the
  // last station on it is at x 227.5, s = 175 m, 20 m beyond the run's.
  runout::io::GridGeometry grid;
  grid.columns = 20;
  grid.rows = 14;
  grid.cell_width = grid.cell_height = 5.0;
  grid.origin_x = 500150.0;
  grid.origin_y = 4000260.0;
  runout::test::write_test_geotiff(folder / "reference.tif", grid, 32633, [](double x, double y) {
    return x >= 500160.0 && x < 500230.0 && y >= 4000200.0 && y < 4000240.0 ? 5.0 : 0.0;
  });
  const auto compared = runout::test::run_runout({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(),
                                                  "--terrain", (folder / "terrain.h5").string(), "--path", (folder / "path.geojson").string(),
                                                  "--reference-raster", (folder / "reference.tif").string(), "--threshold-m", "1", "-o",
                                                  (folder / "compared").string()});
  ASSERT_EQ(compared.exit_code, 0) << compared.errors;
  const auto along = json::parse(std::ifstream(folder / "compared" / "post.json"))["figures"]["path"];
  EXPECT_NEAR(along["reference_s_runout_m"].get<double>(), 175.0, 1e-9) << along.dump();
  EXPECT_NEAR(along["runout_difference_m"].get<double>(), -20.0, 1e-9);
  // A path that is not one line is an input error naming it, before any output.
  std::ofstream(folder / "point.geojson") << R"({"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32633"}},)"
                                          << R"("features":[{"type":"Feature","properties":{},"geometry":{"type":"Point","coordinates":[500100,4000220]}}]})";
  runout::test::expect_input_error({"post", "--simulate", run.string(), "--particles", (folder / "particles.h5").string(), "--path",
                                    (folder / "point.geojson").string(), "-o", (folder / "bad").string()},
                                   {"point.geojson", "must hold one line"}, folder / "bad");
}

}  // namespace
