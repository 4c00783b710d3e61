// The real `runout` binary: exit codes, one-line errors that name the file and the problem,
// and no output left behind after bad input.

#include <gtest/gtest.h>

#include <cmath>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using runout::test::expect_input_error;
using runout::test::run_runout;

runout::io::GridGeometry grid_100() {
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 100;
  grid.cell_width = grid.cell_height = 2.0;
  grid.origin_x = 300000.0;
  grid.origin_y = 4000200.0;
  return grid;
}

double slope(double x, double y) { return 0.1 * (x - 300000.0) + 0.05 * (y - 4000000.0) + 0.3 * std::sin(x / 7.0); }

TEST(RunoutApp, VersionHelpAndInfoExitZero) {
  const auto version = run_runout({"--version"});
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_EQ(version.output.rfind("runout 0.", 0), 0u) << version.output;
  EXPECT_EQ(run_runout({"--help"}).exit_code, 0);
  EXPECT_EQ(run_runout({"terrain", "--help"}).exit_code, 0);
  const auto info = run_runout({"--info"});
  ASSERT_EQ(info.exit_code, 0);
  const auto parsed = nlohmann::json::parse(info.output);
  EXPECT_EQ(parsed["stages"][0]["name"], "terrain");
  // The build is made with OpenMP (setup.sh, CMake's OpenMP REQUIRED), and --info says so.
  EXPECT_TRUE(parsed["features"]["openmp"].get<bool>()) << parsed["features"].dump();
  EXPECT_GE(parsed["features"]["openmp_specification"].get<int>(), 201107) << "OpenMP 3.1 at least";
  EXPECT_GE(parsed["features"]["default_threads"].get<int>(), 1);
  // OpenMP's threads spin 1,000 turns before they sleep (runout sets it and runs itself again),
  // unless the user chose a wait policy, which is kept.
  unsetenv("GOMP_SPINCOUNT");
  unsetenv("OMP_WAIT_POLICY");
  const auto bounded = nlohmann::json::parse(run_runout({"--info"}).output)["features"]["openmp_wait"];
  EXPECT_EQ(bounded["GOMP_SPINCOUNT"], "1000") << bounded.dump();
  EXPECT_TRUE(bounded["OMP_WAIT_POLICY"].is_null());
  setenv("OMP_WAIT_POLICY", "active", 1);
  const auto chosen = nlohmann::json::parse(run_runout({"--info"}).output)["features"]["openmp_wait"];
  unsetenv("OMP_WAIT_POLICY");
  EXPECT_EQ(chosen["OMP_WAIT_POLICY"], "active") << chosen.dump();
  EXPECT_TRUE(chosen["GOMP_SPINCOUNT"].is_null()) << "the user's policy, untouched";
  const auto schema = run_runout({"terrain", "--schema"});
  ASSERT_EQ(schema.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(schema.output)["properties"]["tolerance_m"]["default"], 0.5);
}

TEST(RunoutApp, StageDocsListEveryDeclaredOptionWithItsDefault) {
  for (const std::string stage : {"terrain", "fill", "simulate", "post", "site"}) {
    const auto schema = nlohmann::json::parse(run_runout({stage, "--schema"}).output);
    std::ifstream stream(runout::test::source_path("docs/stages/" + stage + ".md"));
    const std::string page((std::istreambuf_iterator<char>(stream)), std::istreambuf_iterator<char>());
    for (const auto& [name, property] : schema["properties"].items()) {
      const std::string row = "| `" + name + "` | " + property["type"].get<std::string>() + " | ";
      const auto at = page.find(row);
      ASSERT_NE(at, std::string::npos) << "docs/stages/" << stage << ".md lacks option " << name;
      if (property.contains("default")) {
        EXPECT_EQ(page.compare(at + row.size(), property["default"].dump().size(), property["default"].dump()), 0)
            << "default of " << stage << "." << name << " differs from the declaration";
      }
    }
  }
}

TEST(RunoutApp, UnknownSubcommandAndOptionAreUsageErrors) {
  const auto unknown = run_runout({"simulate-everything"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.errors.find("not recognized"), std::string::npos) << unknown.errors;
  EXPECT_EQ(run_runout({"terrain", "--no-such-option", "1"}).exit_code, 2);
  EXPECT_EQ(run_runout({}).exit_code, 2);
}

// --dry-run plans a stage: every option and every check across options, with no input read
// and nothing written; a misconfigured stage is the same one-line error as a run gives.
TEST(RunoutApp, DryRunChecksTheWholeConfigurationAndWritesNothing) {
  const auto folder = runout::test::temp_path("app_dry_run");
  const auto out = folder / "out";
  const auto missing = (folder / "missing.tif").string();  // never read: a plan reads no input
  const auto valid = run_runout({"terrain", "--dry-run", "--dem", missing, "-o", out.string()});
  ASSERT_EQ(valid.exit_code, 0) << valid.errors;
  EXPECT_NE(valid.output.find("terrain: the configuration from command line is valid"), std::string::npos) << valid.output;
  EXPECT_FALSE(fs::exists(out));
  expect_input_error({"terrain", "--dry-run", "--dem", missing, "--refine-tolerance-m", "1", "-o", out.string()},
                     {"/refine_tolerance_m", "given without a refine polygon"}, out);
  expect_input_error({"fill", "--dry-run", "--terrain", missing, "--depth-m", "5", "--materials", R"([{"id": 0, "model": "liang2017_dilatancy"}])",
                      "-o", out.string()},
                     {"/source_polygon", "required with depth_m"}, out);
  expect_input_error({"site", "--dry-run", "--cell-size-m", "7", "-o", out.string()}, {"/cell_size_m", "does not divide"}, out);
  expect_input_error({"simulate", "--dry-run", "--particles", missing, "--end-time-s", "1", "--set",
                      R"(materials=[{"id":0,"model":"linear_elastic","parameters":{}}])", "-o", out.string()},
                     {"/materials/0"}, out);
}

// A stage's --config takes {"$include": ...} and its --set reaches into structured options
// with a dotted key, as a pipeline's do.
TEST(RunoutApp, StageConfigsIncludeFilesAndSetDottedKeys) {
  const auto folder = runout::test::temp_path("app_dotted_set");
  const auto out = folder / "out";
  const nlohmann::json fill = {{"terrain", (folder / "never_read.h5").string()},
                               {"thickness", (folder / "never_read.tif").string()},
                               {"materials", {{{"$include", runout::test::source_path("data/materials/shenzhen_landfill.json").string()}}}}};
  const auto config = folder / "fill.json";
  std::ofstream(config) << fill.dump();
  const auto valid = run_runout({"fill", "--dry-run", "-c", config.string(), "--set", "materials.0.parameters.initial_solid_fraction=0.6",
                                 "-o", out.string()});
  EXPECT_EQ(valid.exit_code, 0) << valid.errors;
  expect_input_error({"fill", "--dry-run", "-c", config.string(), "--set", "materials.0.parameters.initial_solid_fraction=1.5", "-o",
                      out.string()},
                     {"/materials/0", "initial_solid_fraction"}, out);
  expect_input_error({"fill", "--dry-run", "-c", config.string(), "--set", "materials.3.parameters.initial_solid_fraction=0.6", "-o",
                      out.string()},
                     {"--set 'materials.3.parameters.initial_solid_fraction'", "index 3 is beyond"}, out);
  expect_input_error({"fill", "--dry-run", "--terrain", "t.h5", "--thickness", "t.tif", "--set", "materials.0.id=0", "-o", out.string()},
                     {"--set 'materials.0.id'", "materials is not given"}, out);
}

TEST(RunoutApp, TerrainRunsOnTheBundledDemAndWritesEverything) {
  const auto folder = runout::test::temp_path("app_frasse");
  const auto dem = runout::test::data_path("frasse-kotropi-landslides/Frasse_Landslide_data.tif");
  const auto result = run_runout({"terrain", "--dem", dem.string(), "--tolerance-m", "2", "-o", (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = nlohmann::json::parse(std::ifstream(folder / "out" / "terrain.json"));
  for (const auto& file : summary["files"]) EXPECT_TRUE(fs::exists(file.get<std::string>())) << file;
  EXPECT_EQ(summary["files"].size(), 5u);  // log, h5, vtp, tif, json
  for (const auto& entry : fs::directory_iterator(folder / "out"))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  EXPECT_LE(summary["figures"]["error"]["max_m"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(summary["parameters"]["tolerance_m"].get<double>(), 2.0);
}

TEST(RunoutApp, ConfigFileAndSetOverrides) {
  const auto folder = runout::test::temp_path("app_config");
  runout::test::write_test_geotiff(folder / "dem.tif", grid_100(), 32633, slope);
  std::ofstream(folder / "terrain.json") << nlohmann::json{{"dem", (folder / "dem.tif").string()}, {"tolerance_m", 0.05}}.dump();
  const auto result = run_runout({"terrain", "-c", (folder / "terrain.json").string(), "--set", "tolerance_m=0.25", "-o",
                                  (folder / "out").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = nlohmann::json::parse(std::ifstream(folder / "out" / "terrain.json"));
  EXPECT_DOUBLE_EQ(summary["parameters"]["tolerance_m"].get<double>(), 0.25);
  expect_input_error({"terrain", "-c", (folder / "terrain.json").string(), "--set", "tolerence_m=1", "-o", (folder / "bad").string()},
                     {"unknown option 'tolerence_m'"}, folder / "bad");
}

TEST(RunoutApp, BadInputsGiveOneLineErrorsAndNoOutput) {
  const auto folder = runout::test::temp_path("app_bad_inputs");
  const auto out = folder / "out";
  const auto grid = grid_100();
  runout::test::write_test_geotiff(folder / "good.tif", grid, 32633, slope);
  runout::test::write_test_geotiff(folder / "no_crs.tif", grid, 0, slope);
  runout::test::write_test_geotiff(folder / "all_nodata.tif", grid, 32633, slope, [](double, double) { return true; });
  std::ofstream(folder / "not_a_raster.tif") << "elevation,1,2,3\n";
  // Implausible values without a declared NoData: a 1e30 marker, NaN holes.
  const double x_marked = grid.centre_x(3), y_marked = grid.centre_y(4);
  runout::test::write_test_geotiff(folder / "marker.tif", grid, 32633,
                                   [&](double x, double y) { return x == x_marked && y == y_marked ? 1e30 : slope(x, y); });
  runout::test::write_test_geotiff(folder / "nan_holes.tif", grid, 32633,
                                   [&](double x, double y) { return x < x_marked ? std::nan("") : slope(x, y); });

  expect_input_error({"terrain", "--dem", (folder / "missing.tif").string(), "-o", out.string()},
                     {"missing.tif", "file not found"}, out);
  // A relative path is the working folder's, and the error says so (a config file's own folder
  // is not its base, as in a pipeline).
  expect_input_error({"terrain", "--dem", "no/such/dem.tif", "-o", out.string()},
                     {"'no/such/dem.tif': file not found (a relative path, taken from the working folder '"}, out);
  expect_input_error({"terrain", "--dem", (folder / "not_a_raster.tif").string(), "-o", out.string()},
                     {"not_a_raster.tif", "not a raster"}, out);
  expect_input_error({"terrain", "--dem", (folder / "no_crs.tif").string(), "-o", out.string()},
                     {"no_crs.tif", "no coordinate reference system"}, out);
  expect_input_error({"terrain", "--dem", (folder / "all_nodata.tif").string(), "-o", out.string()},
                     {"all_nodata.tif", "no data"}, out);
  expect_input_error({"terrain", "--dem", (folder / "good.tif").string(), "--tolerance-m", "0", "-o", out.string()},
                     {"/tolerance_m", "must be > 0"}, out);
  expect_input_error({"terrain", "--dem", (folder / "good.tif").string(), "--tolerance-m", "-1", "-o", out.string()},
                     {"/tolerance_m", "must be > 0"}, out);
  expect_input_error({"terrain", "--dem", (folder / "good.tif").string(), "--tolerance-m", "half", "-o", out.string()},
                     {"--tolerance-m", "not a finite number"}, out);
  expect_input_error({"terrain", "-o", out.string()}, {"give a dem, contours, or both"}, out);
  expect_input_error({"terrain", "--dem", (folder / "marker.tif").string(), "-o", out.string()},
                     {"marker.tif", "column 3, row 4", "beyond any height on Earth", "NoData"}, out);
  expect_input_error({"terrain", "--dem", (folder / "nan_holes.tif").string(), "-o", out.string()},
                     {"nan_holes.tif", "cells are NaN but the raster declares no NoData"}, out);
  // A working CRS not in metres: degrees, and US survey feet.
  expect_input_error({"terrain", "--dem", (folder / "good.tif").string(), "--target-epsg", "4326", "-o", out.string()},
                     {"/target_epsg", "EPSG:4326", "in degrees", "projected CRS in metres"}, out);
  expect_input_error({"terrain", "--dem", (folder / "good.tif").string(), "--target-epsg", "2229", "-o", out.string()},
                     {"/target_epsg", "EPSG:2229", "foot"}, out);
}

TEST(RunoutApp, BadContoursGiveOneLineErrorsAndNoOutput) {
  const auto folder = runout::test::temp_path("app_bad_contours");
  const auto out = folder / "out";
  const auto write = [&](const std::string& name, const std::string& features) {
    std::ofstream(folder / name) << R"({"type":"FeatureCollection","crs":{"type":"name","properties":{"name":"EPSG:32633"}},"features":[)"
                                 << features << "]}";
  };
  const auto line = [](int elevation, const std::string& coordinates) {
    return R"({"type":"Feature","properties":{"ELEV":)" + std::to_string(elevation) +
           R"(},"geometry":{"type":"LineString","coordinates":)" + coordinates + "}}";
  };
  write("good.geojson", line(10, "[[300000,4000000],[300100,4000000]]") + "," + line(20, "[[300000,4000050],[300100,4000060]]") +
                            "," + line(30, "[[300000,4000100],[300100,4000120]]"));
  write("mutual.geojson", line(10, "[[300000,4000000],[300100,4000000]]") + "," + line(20, "[[300000,4000050],[300100,3999990]]"));
  write("self.geojson", line(10, "[[300000,4000000],[300100,4000100],[300100,4000000],[300000,4000100]]"));
  // A contour at 1e308 m: a missing-value marker, not a height.
  write("marker.geojson", line(10, "[[300000,4000000],[300100,4000000]]") + "," +
                              R"({"type":"Feature","properties":{"ELEV":1e308},"geometry":{"type":"LineString","coordinates":[[300000,4000050],[300100,4000060]]}})");

  expect_input_error({"terrain", "--contours", (folder / "good.geojson").string(), "--contour-elevation-field", "height",
                      "-o", out.string()},
                     {"good.geojson", "no field 'height'", "ELEV"}, out);
  expect_input_error({"terrain", "--contours", (folder / "good.geojson").string(), "-o", out.string()},
                     {"/contour_elevation_field", "required with contours"}, out);
  expect_input_error({"terrain", "--contours", (folder / "mutual.geojson").string(), "--contour-elevation-field", "ELEV",
                      "-o", out.string()},
                     {"mutual.geojson", "crosses feature"}, out);
  expect_input_error({"terrain", "--contours", (folder / "self.geojson").string(), "--contour-elevation-field", "ELEV",
                      "-o", out.string()},
                     {"self.geojson", "crosses itself"}, out);
  expect_input_error({"terrain", "--contours", (folder / "marker.geojson").string(), "--contour-elevation-field", "ELEV",
                      "-o", out.string()},
                     {"marker.geojson", "feature 1", "beyond any height on Earth"}, out);
  // The good file works.
  const auto result = run_runout({"terrain", "--contours", (folder / "good.geojson").string(), "--contour-elevation-field",
                                  "ELEV", "-o", out.string()});
  EXPECT_EQ(result.exit_code, 0) << result.errors;
}

}  // namespace

namespace {

// The command line as users expect: help names each flag's type, an unknown stage option names
// the closest known one at the stage, and a bad value names the flag as it was typed.
TEST(RunoutApp, HelpIsTypedAndAMistypedFlagIsNamedWithItsClosestOne) {
  const auto help = runout::test::run_runout({"simulate", "--help"});
  ASSERT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--end-time-s FLOAT"), std::string::npos) << help.output;
  EXPECT_NE(help.output.find("--wall-layers INT"), std::string::npos);
  EXPECT_NE(help.output.find("--terrain PATH"), std::string::npos);
  EXPECT_NE(help.output.find("--kernel {cubic_spline|wendland_c2}"), std::string::npos);
  const auto folder = runout::test::temp_path("app_flags");
  runout::test::expect_input_error({"simulate", "--end-time", "5", "-o", (folder / "out").string()},
                                   {"runout simulate: unknown option --end-time", "did you mean --end-time-s?"}, folder / "out");
  runout::test::expect_input_error({"terrain", "--tolerance-m", "abc", "--dem", "x.tif", "-o", (folder / "out").string()},
                                   {"terrain: --tolerance-m: 'abc' is not a finite number"}, folder / "out");
  runout::test::expect_input_error({"terrain", "--set", "tolerance_m=abc", "--dem", "x.tif", "-o", (folder / "out").string()},
                                   {"terrain: --set tolerance_m: 'abc'"}, folder / "out");
}

}  // namespace

namespace {

// `runout init DIR` writes a pipeline to start an event from: it names the files to provide
// (validation refuses it until they are there, naming the DEM), validates with the bundled La
// Frasse DEM and polygon put in their place, and is never written over.
TEST(RunoutApp, InitWritesAStarterPipelineThatValidatesOnceItsFilesAreThere) {
  const auto folder = runout::test::temp_path("app_init") / "my_event";
  const auto made = runout::test::run_runout({"init", folder.string()});
  ASSERT_EQ(made.exit_code, 0) << made.errors;
  ASSERT_TRUE(std::filesystem::exists(folder / "pipeline.json"));
  ASSERT_TRUE(std::filesystem::exists(folder / "README.md"));
  const auto empty = runout::test::run_runout({"pipeline", "validate", (folder / "pipeline.json").string()});
  EXPECT_EQ(empty.exit_code, 2);
  EXPECT_NE(empty.errors.find("dem.tif"), std::string::npos) << empty.errors;
  std::filesystem::copy_file(runout::test::source_path("data/frasse-kotropi-landslides/Frasse_Landslide_data.tif"), folder / "dem.tif");
  std::filesystem::copy_file(runout::test::source_path("data/demo/frasse_source.geojson"), folder / "release.geojson");
  const auto ready = runout::test::run_runout({"pipeline", "validate", (folder / "pipeline.json").string()});
  ASSERT_EQ(ready.exit_code, 0) << ready.errors;
  EXPECT_NE(ready.output.find("4 stages"), std::string::npos) << ready.output;
  EXPECT_NE(ready.output.find("  terrain (terrain): runs"), std::string::npos) << ready.output;
  const auto again = runout::test::run_runout({"init", folder.string()});
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.errors.find("exists; runout never replaces a file it did not write"), std::string::npos) << again.errors;
}

}  // namespace
