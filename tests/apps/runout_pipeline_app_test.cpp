// `runout site` and `runout pipeline` through the real binary: the site's rasters and
// outline read back with GDAL, CRS and provenance intact; a pipeline validated completely
// before anything runs (errors name the JSON path); a small chain site -> terrain -> fill ->
// simulate -> post -> sweep that runs, reuses unchanged stages and reruns what an override
// changes; and its report.

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogrsf_frmts.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(RunoutSiteApp, WritesTheSiteInUtm49NWithTheOutlineMarkedAsAReconstruction) {
  const auto folder = runout::test::temp_path("site_app");
  const auto result = runout::test::run_runout({"site", "--cell-size-m", "10", "-o", (folder / "site").string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  GDALAllRegister();
  OGRSpatialReference utm49;
  utm49.importFromEPSG(32649);
  GDALDataset* bedrock = static_cast<GDALDataset*>(GDALOpen((folder / "site" / "bedrock.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(bedrock, nullptr);
  EXPECT_TRUE(bedrock->GetSpatialRef()->IsSame(&utm49));
  double transform[6];
  bedrock->GetGeoTransform(transform);
  EXPECT_EQ(transform[0], 800020.0);
  EXPECT_EQ(transform[3], 2514880.0);
  EXPECT_EQ(transform[1], 10.0);
  EXPECT_EQ(bedrock->GetRasterXSize(), 200);
  EXPECT_EQ(bedrock->GetRasterYSize(), 250);
  GDALClose(bedrock);
  GDALDataset* outline = static_cast<GDALDataset*>(
      GDALOpenEx((folder / "site" / "deposit_outline_reconstructed.gpkg").c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr));
  ASSERT_NE(outline, nullptr);
  OGRLayer* layer = outline->GetLayer(0);
  EXPECT_TRUE(layer->GetSpatialRef()->IsSame(&utm49));
  OGRFeature* feature = layer->GetNextFeature();
  ASSERT_NE(feature, nullptr);
  EXPECT_EQ(feature->GetFieldAsInteger("reconstruction"), 1);
  EXPECT_NE(std::string(feature->GetFieldAsString("source")).find("NOT a survey"), std::string::npos);
  EXPECT_NEAR(feature->GetGeometryRef()->toPolygon()->get_Area(), 381800.0, 1e-3);
  OGRFeature::DestroyFeature(feature);
  GDALClose(outline);
  const auto summary = json::parse(std::ifstream(folder / "site" / "site.json"));
  EXPECT_NEAR(summary["figures"]["fill_volume_m3"].get<double>(), 6.0446e6, 0.002 * 6.0446e6);
  EXPECT_TRUE(summary["reconstruction"].get<bool>());
  // A cell that does not divide the extent is a configuration error.
  runout::test::expect_input_error({"site", "--cell-size-m", "7", "-o", (folder / "bad").string()}, {"cell_size_m", "7"}, folder / "bad");
}

/// A small but complete pipeline on the site: 50 m particles, 1 s of simulated time.
json small_pipeline(const fs::path& folder) {
  const std::string material = runout::test::source_path("data/materials/shenzhen_landfill.json").string();
  return {{"name", "test chain"},
          {"output", (folder / "run").string()},
          {"stages",
           {{{"name", "site"}, {"stage", "site"}, {"options", {{"cell_size_m", 25}}}},
            {{"name", "terrain"}, {"stage", "terrain"}, {"options", {{"dem", "{site}/bedrock.tif"}, {"tolerance_m", 2.0}}}},
            {{"name", "fill"},
             {"stage", "fill"},
             {"options", {{"terrain", "{terrain}/terrain.h5"}, {"thickness", "{site}/fill_thickness.tif"}, {"dx_m", 50}, {"m0", 0.57}}}},
            {{"name", "simulate"},
             {"stage", "simulate"},
             {"options",
              {{"particles", "{fill}/particles.h5"},
               {"terrain", "{terrain}/terrain.h5"},
               {"materials", {{{"$include", material}, {"$patch", {{"parameters", {{"water_bulk_modulus_pa", 2.15e7}}}}}}}},
               {"basal_friction_deg", 30.0},
               {"end_time_s", 1.0},
               {"relaxation_time_s", 0.0}}}},
            {{"name", "post"}, {"stage", "post"}, {"options", {{"simulate", "{simulate}"}, {"surveyed_outline", "{site}/deposit_outline_reconstructed.gpkg"}}}},
            {{"name", "sweep"},
             {"stage", "sweep"},
             {"options",
              {{"stages", {"fill", "simulate", "post"}},
               {"parameter", "fill.m0"},
               {"values", {0.57, 0.6}},
               {"reference", "fill.m0=0.57"},
               {"published", {{"label", "Liang et al. (2017)"}, {"values", {0.57, 0.64}}, {"L_M_m", {960.0, nullptr}}}}}}}}}};
}

fs::path write_pipeline(const fs::path& path, const json& pipeline) {
  std::ofstream(path) << pipeline.dump(2);
  return path;
}

std::map<std::string, std::string> statuses(const fs::path& run) {
  std::map<std::string, std::string> result;
  const json pipeline = json::parse(std::ifstream(run / "pipeline.json"));  // kept alive over the loop
  for (const auto& record : pipeline["run"]["stages"])
    result[record["name"].get<std::string>()] = record["status"].get<std::string>();
  return result;
}

TEST(RunoutPipelineApp, RunsReusesAndRerunsWhatAnOverrideChanges) {
  const auto folder = runout::test::temp_path("pipeline_app_run");
  const fs::path file = write_pipeline(folder / "p.json", small_pipeline(folder));
  const auto validated = runout::test::run_runout({"pipeline", "validate", file.string()});
  ASSERT_EQ(validated.exit_code, 0) << validated.errors;
  EXPECT_NE(validated.output.find("6 stages (2 sweep cases)"), std::string::npos) << validated.output;
  EXPECT_FALSE(fs::exists(folder / "run")) << "validate writes nothing";

  const auto first = runout::test::run_runout({"--threads", "1", "pipeline", "run", file.string()});
  ASSERT_EQ(first.exit_code, 0) << first.errors;
  for (const char* name : {"pipeline.json", "pipeline.log", "report.md", "site/site.json", "terrain/terrain.json", "fill/fill.json",
                           "simulate/simulate.json", "post/post.json", "post/deposit_map.png", "sweep/sweep.csv", "sweep/sweep_L_M.png",
                           "sweep/sweep_peak_kinetic_energy.png", "sweep/fill.m0=0.6/post/post.json"})
    EXPECT_TRUE(fs::exists(folder / "run" / name)) << name;
  for (const auto& [name, status] : statuses(folder / "run")) EXPECT_EQ(status, "ran") << name;
  std::ifstream csv(folder / "run" / "sweep" / "sweep.csv");
  std::string header, row1, row2, extra;
  std::getline(csv, header);
  std::getline(csv, row1);
  std::getline(csv, row2);
  EXPECT_EQ(row1.rfind("fill.m0=0.57,0.57,", 0), 0u) << row1;
  EXPECT_EQ(row2.rfind("fill.m0=0.6,0.6,", 0), 0u) << row2;
  EXPECT_FALSE(std::getline(csv, extra));
  // Against the reference case: itself has no error and the same deposit.
  const auto sweep = json::parse(std::ifstream(folder / "run" / "sweep" / "sweep.json"));
  EXPECT_EQ(sweep["rows"][0]["L_M_error"], 0.0);
  EXPECT_NEAR(sweep["rows"][0]["deposit_iou_with_reference"].get<double>(), 1.0, 1e-9);
  EXPECT_TRUE(sweep["rows"][1]["deposit_iou_with_reference"].is_number());
  EXPECT_TRUE(fs::exists(folder / "run" / "sweep" / "sweep_speed_error.png"));
  // The case m0 = 0.57 is the pipeline's own chain: its figures are those stages', not a second run.
  EXPECT_FALSE(fs::exists(folder / "run" / "sweep" / "fill.m0=0.57")) << "the base case must not be simulated twice";
  const auto post = json::parse(std::ifstream(folder / "run" / "post" / "post.json"));
  EXPECT_EQ(sweep["rows"][0]["L_M"], post["figures"]["L_M_m"]);
  std::ifstream log_file(folder / "run" / "pipeline.log");
  const std::string log((std::istreambuf_iterator<char>(log_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("fill.m0=0.57]: the pipeline's own stages, not run again"), std::string::npos) << log;
  std::ifstream report_file(folder / "run" / "report.md");
  const std::string report((std::istreambuf_iterator<char>(report_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("![deposit_map.png](post/deposit_map.png)"), std::string::npos);
  EXPECT_NE(report.find("## Sweep sweep"), std::string::npos);

  // Nothing changed: every stage is reused.
  const auto second = runout::test::run_runout({"pipeline", "run", file.string()});
  ASSERT_EQ(second.exit_code, 0) << second.errors;
  for (const auto& [name, status] : statuses(folder / "run"))
    if (name != "sweep") {
      EXPECT_EQ(status, "reused") << name;
    }
  // An option named at its default value changes nothing (the reuse key holds the options
  // with their defaults, so that a default changed between builds is not taken as unchanged).
  const auto at_default = runout::test::run_runout({"pipeline", "run", file.string(), "--set", "fill.k0_on=effective"});
  ASSERT_EQ(at_default.exit_code, 0) << at_default.errors;
  for (const auto& [name, status] : statuses(folder / "run"))
    if (name != "sweep") {
      EXPECT_EQ(status, "reused") << name;
    }
  // An override of the fill reruns the fill and what reads it, not the site or the terrain.
  const auto third = runout::test::run_runout({"pipeline", "run", file.string(), "--set", "fill.m0=0.6"});
  ASSERT_EQ(third.exit_code, 0) << third.errors;
  const auto after = statuses(folder / "run");
  EXPECT_EQ(after.at("site"), "reused");
  EXPECT_EQ(after.at("terrain"), "reused");
  EXPECT_EQ(after.at("fill"), "ran");
  EXPECT_EQ(after.at("simulate"), "ran");
  EXPECT_EQ(after.at("post"), "ran");
  EXPECT_EQ(json::parse(std::ifstream(folder / "run" / "pipeline.json"))["stages"][2]["options"]["m0"], 0.6) << "the effective pipeline";
}

// A pipeline killed (SIGKILL) while simulate runs: run again, the finished stages are reused
// and simulate resumes from its checkpoint instead of starting over.
TEST(RunoutPipelineApp, AKilledRunResumesWhereItStopped) {
  const auto folder = runout::test::temp_path("pipeline_app_kill");
  json pipeline = small_pipeline(folder);
  pipeline["stages"].erase(5);  // no sweep
  pipeline["stages"][3]["options"]["end_time_s"] = 120.0;  // seconds of wall time: long enough to be killed under load
  pipeline["stages"][3]["options"]["checkpoint_interval_s"] = 0.2;
  const fs::path file = write_pipeline(folder / "p.json", pipeline);
  ASSERT_TRUE(runout::test::kill_when_exists({"--threads", "1", "pipeline", "run", file.string()},
                                             folder / "run" / "simulate" / ".simulate-work" / "checkpoint.h5", std::chrono::milliseconds(20)))
      << "the run finished before it could be killed; lengthen it";
  EXPECT_FALSE(fs::exists(folder / "run" / "report.md"));
  const auto again = runout::test::run_runout({"--threads", "1", "pipeline", "run", file.string()});
  ASSERT_EQ(again.exit_code, 0) << again.errors;
  const auto after = statuses(folder / "run");
  EXPECT_EQ(after.at("site"), "reused");
  EXPECT_EQ(after.at("fill"), "reused");
  EXPECT_EQ(after.at("simulate"), "ran");
  const auto simulated = json::parse(std::ifstream(folder / "run" / "simulate" / "simulate.json"));
  EXPECT_TRUE(simulated["figures"].contains("time_s"));
  EXPECT_TRUE(simulated["resumed_from_s"].is_number()) << "simulate continued from its checkpoint";
}

TEST(RunoutPipelineApp, BadPipelinesAreOneLineErrorsWithTheirJsonPath) {
  const auto folder = runout::test::temp_path("pipeline_app_bad");
  const auto expect = [&](const std::string& name, const json& pipeline, const std::vector<std::string>& fragments,
                          const std::vector<std::string>& extra = {}) {
    std::vector<std::string> arguments{"pipeline", "run", write_pipeline(folder / (name + ".json"), pipeline).string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    runout::test::expect_input_error(arguments, fragments, folder / "run");
  };
  json p = small_pipeline(folder);
  p["colour"] = "red";
  expect("unknown_key", p, {"/colour", "unknown key"});
  p = small_pipeline(folder);
  p["stages"][2]["options"]["dx_m"] = "fifty";
  expect("wrong_type", p, {"/stages/2/options/dx_m", "number"});
  p = small_pipeline(folder);
  p["stages"][2]["options"]["density"] = 2000;
  expect("unknown_option", p, {"/stages/2/options/density", "unknown option"});
  p = small_pipeline(folder);
  p["stages"][1]["stage"] = "terain";
  expect("unknown_stage", p, {"terain", "not recognized"});
  p = small_pipeline(folder);
  p["stages"][1]["options"]["dem"] = "{fill}/bedrock.tif";
  expect("later_stage", p, {"/stages/1/options/dem", "{fill}"});
  p = small_pipeline(folder);
  p["stages"][2]["options"]["thickness"] = (folder / "missing.tif").string();
  expect("missing_input", p, {"/stages/2/options/thickness", "missing.tif", "does not exist"});
  p = small_pipeline(folder);
  p["stages"][5]["options"]["values"] = {0.57, "dense"};
  expect("bad_sweep_value", p, {"/stages/5/options/values/1", "m0"});
  // Two cases of one folder would overwrite each other's results and give two rows of one name.
  p = small_pipeline(folder);
  p["stages"][5]["options"]["values"] = {0.57, 0.6, 0.60};
  expect("duplicate_sweep_label", p, {"/stages/5/options/values/2", "fill.m0=0.6", "same"});
  p = small_pipeline(folder);
  p["stages"][5]["options"].erase("parameter");
  p["stages"][5]["options"].erase("values");
  p["stages"][5]["options"].erase("reference");
  p["stages"][5]["options"].erase("published");
  p["stages"][5]["options"]["cases"] = {{{"label", "dense/1"}, {"set", {{"fill.m0", 0.63}}}}, {{"label", "dense:1"}, {"set", {{"fill.m0", 0.64}}}}};
  expect("same_case_folder", p, {"/stages/5/options/cases/1", "dense_1"});
  // Published values to plot beside the sweep: lists as long as their values, numbers or null.
  p = small_pipeline(folder);
  p["stages"][5]["options"]["published"] = {{"label", "paper"}, {"values", {0.57, 0.64}}, {"L_M_m", {960.0}}};
  expect("short_published_list", p, {"/stages/5/options/published/L_M_m", "1 entries", "values has 2"});
  p["stages"][5]["options"]["published"]["L_M_m"] = {960.0, "114"};
  expect("published_text", p, {"/stages/5/options/published/L_M_m/1", "finite number"});
  expect("bad_set", small_pipeline(folder), {"--set", "no stage named 'fil'"}, {"--set", "fil.m0=0.6"});
  // What only simulate knows (options that need each other, a material's parameters) is
  // checked before the first stage runs too.
  p = small_pipeline(folder);
  p["stages"][3]["options"]["basal_friction_weakened_deg"] = 25.0;
  expect("needs_weakening_speed", p, {"/stages/3/options/weakening_speed_m_s"});
  p = small_pipeline(folder);
  p["stages"][3]["options"]["materials"][0]["$patch"]["parameters"]["friction_angle_deg"] = 95.0;
  expect("bad_material", p, {"/stages/3/options", "friction_angle_deg"});
}

}  // namespace
