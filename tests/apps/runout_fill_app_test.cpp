// `runout fill` through the real binary: every bad input is a one-line error with exit code
// 2 and no output folder.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>

#include "runout/io/terrain_file.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using runout::test::expect_input_error;
using runout::test::run_runout;

constexpr double kX0 = 500000.0, kY0 = 4000000.0;
const std::string kCrs = R"("crs":{"type":"name","properties":{"name":"EPSG:32633"}})";

struct Scene {
  fs::path folder, terrain, thickness;
};

/// A flat terrain at 100 m on local [0, 200] x [0, 150] and a 10 m thick layer raster over it.
Scene scene(const std::string& name) {
  Scene s;
  s.folder = runout::test::temp_path(name);
  const auto mesh = runout::test::grid_mesh(0.0, 0.0, 20, 15, 10.0, [](double, double) { return 100.0; }, {kX0, kY0, 0.0}, 32633);
  runout::io::write_terrain_hdf5(s.folder / "terrain.h5", mesh, "test");
  runout::io::GridGeometry grid;
  grid.columns = 150;
  grid.rows = 100;
  grid.cell_width = grid.cell_height = 1.0;
  grid.origin_x = kX0 + 25.0;
  grid.origin_y = kY0 + 125.0;
  runout::test::write_test_geotiff(s.folder / "thickness.tif", grid, 32633, [](double, double) { return 10.0; });
  s.terrain = s.folder / "terrain.h5";
  s.thickness = s.folder / "thickness.tif";
  return s;
}

/// The paper's landfill material with Table 1's values (the dilatancy model's defaults).
const char* const kTable1 = R"([{"id": 0, "model": "liang2017_dilatancy"}])";

TEST(RunoutFillApp, FillsALayerAndWritesEverything) {
  const auto s = scene("fill_app_good");
  const auto result = run_runout({"fill", "--terrain", s.terrain.string(), "--thickness", s.thickness.string(), "--dx-m", "2",
                                  "--materials", kTable1, "-o", (s.folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = nlohmann::json::parse(std::ifstream(s.folder / "out" / "fill.json"));
  for (const auto& file : summary["files"]) EXPECT_TRUE(fs::exists(file.get<std::string>())) << file;
  EXPECT_EQ(summary["files"].size(), 4u);  // log, h5, vtp, json
  // 10 m over the raster's centres, local [25.5, 174.5] x [25.5, 124.5]: 149 m x 99 m x 10 m.
  EXPECT_NEAR(summary["figures"]["volume_particles_m3"].get<double>(), 149.0 * 99.0 * 10.0, 0.01 * 147510.0);
}

TEST(RunoutFillApp, BadInputsGiveOneLineErrorsAndNoOutput) {
  const auto s = scene("fill_app_bad");
  const auto out = s.folder / "out";
  const std::vector<std::string> terrain = {"fill", "--terrain", s.terrain.string(), "--materials", kTable1};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> arguments = terrain;
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    arguments.insert(arguments.end(), {"-o", out.string()});
    return arguments;
  };
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 50;
  grid.cell_width = grid.cell_height = 4.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + 200.0;
  // A top surface below the terrain everywhere: nothing to fill.
  runout::test::write_test_geotiff(s.folder / "low_top.tif", grid, 32633, [](double, double) { return 90.0; });
  // A raster 50 km away.
  auto far = grid;
  far.origin_x += 50000.0;
  runout::test::write_test_geotiff(s.folder / "far.tif", far, 32633, [](double, double) { return 5.0; });
  // A raster on Mars: no transformation to an Earth CRS exists.
  {
    runout::test::write_test_geotiff(s.folder / "mars.tif", grid, 0, [](double, double) { return 5.0; });
    std::ofstream(s.folder / "mars.tif.aux.xml")
        << R"(<PAMDataset><SRS>GEOGCS["Mars 2000",DATUM["D_Mars_2000",SPHEROID["Mars_2000_IAU_IAG",3396190.0,169.894447223612]],PRIMEM["Greenwich",0],UNIT["Degree",0.0174532925199433]]</SRS><GeoTransform>10, 0.0001, 0, 20, 0, -0.0001</GeoTransform></PAMDataset>)";
  }
  std::ofstream(s.folder / "far.geojson") << "{\"type\":\"FeatureCollection\"," << kCrs
                                          << R"(,"features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[600000,4000000],[600100,4000000],[600100,4000100],[600000,4000000]]]}}]})";

  expect_input_error(with({"--top-surface", (s.folder / "low_top.tif").string()}), {"empty"}, out);
  expect_input_error(with({"--thickness", s.thickness.string(), "--dx-m", "0"}), {"/dx_m", "must be > 0"}, out);
  expect_input_error(with({"--thickness", s.thickness.string(), "--dx-m", "-5"}), {"/dx_m", "must be > 0"}, out);
  expect_input_error(with({"--thickness", s.thickness.string(), "--dx-m", "12"}), {"coarser than the fill", "thickest sample"}, out);
  // A spacing wider than the source's whole extent samples it nowhere: not "the fill is empty".
  expect_input_error(with({"--thickness", s.thickness.string(), "--dx-m", "1e308"}), {"dx_m", "wider than the source's plan extent"}, out);
  expect_input_error(with({"--thickness", (s.folder / "far.tif").string()}), {"far.tif", "does not overlap the terrain"}, out);
  expect_input_error(with({"--thickness", (s.folder / "mars.tif").string()}), {"mars.tif", "cannot be reprojected"}, out);
  expect_input_error(with({"--source-polygon", (s.folder / "far.geojson").string(), "--depth-m", "5"}),
                     {"far.geojson", "lies outside the terrain"}, out);
  // UTM numbers in a GeoJSON without a "crs" member, which RFC 7946 makes WGS 84.
  std::ofstream(s.folder / "no_crs.geojson")
      << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[600000,4000000],[600100,4000000],[600100,4000100],[600000,4000000]]]}}]})";
  expect_input_error(with({"--source-polygon", (s.folder / "no_crs.geojson").string(), "--depth-m", "5"}),
                     {"no_crs.geojson", "in degrees", "no longitude and latitude", "declare the file's CRS"}, out);
  expect_input_error({"fill", "--terrain", s.terrain.string(), "--thickness", s.thickness.string(), "--materials",
                      R"([{"id": 0, "model": "liang2017_dilatancy", "parameters": {"initial_solid_fraction": 1.2}}])", "-o", out.string()},
                     {"/materials/0", "initial_solid_fraction"}, out);
  expect_input_error({"fill", "--terrain", s.terrain.string(), "--thickness", s.thickness.string(), "--materials",
                      R"([{"id": 1, "model": "liang2017_dilatancy"}])", "-o", out.string()},
                     {"/materials", "needs material id 0"}, out);
  // The options the material table replaced name their new home.
  expect_input_error(with({"--thickness", s.thickness.string(), "--set", "m0=0.6"}),
                     {"'m0' is no longer an option of fill", "initial_solid_fraction"}, out);
  expect_input_error(with({"--thickness", s.thickness.string(), "--set", "friction_angle_deg=35"}),
                     {"'friction_angle_deg' is no longer an option of fill", "friction_angle_deg in /materials"}, out);
  expect_input_error(with({"--thickness", s.thickness.string(), "--depth-m", "5"}), {"exactly one of"}, out);
  expect_input_error(with({}), {"exactly one of"}, out);
  expect_input_error({"fill", "--terrain", (s.folder / "missing.h5").string(), "--thickness", s.thickness.string(), "--materials", kTable1,
                      "-o", out.string()},
                     {"missing.h5", "file not found"}, out);
}

}  // namespace
