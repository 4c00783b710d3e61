// A mass released on terrain from the terrain stage's real DEM comes to rest, with no
// leaks. The three stages run through the real binary on the bundled La Frasse DEM
// (data/frasse-kotropi-landslides, 1 arc-second, MIT): terrain -> fill (a dome 12 m high and
// 100 m across, dx 5 m, on a 30-40 degree slope of the upper slide) -> simulate (dry
// Drucker-Prager, phi 30 deg, basal friction 25 deg, 180 s). The physics sets the outcome: the
// mass is steeper than its basal friction where it starts, so it must slide, and it must stop
// where the slope falls below 25 degrees, since nothing else keeps it moving.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path write_json(const fs::path& path, const json& value) {
  std::ofstream(path) << value.dump(2);
  return path;
}

TEST(RunoutRealDem, AMassReleasedOnLaFrasseSlidesAndComesToRest) {
  const auto folder = runout::test::temp_path("real_dem_rest");
  const auto data = [](const char* name) { return runout::test::data_path(std::string("frasse-kotropi-landslides/") + name).string(); };
  // The terrain of pipelines/lafrasse_dome.json: 1 m tolerance, 0.25 m inside the slide.
  const json terrain = {{"dem", data("Frasse_Landslide_data.tif")},
                        {"tolerance_m", 1.0},
                        {"refine", data("Frasse_Landslide_boundary.kml")},
                        {"refine_tolerance_m", 0.25},
                        {"output", (folder / "terrain").string()}};
  auto run = runout::test::run_runout({"terrain", "-c", write_json(folder / "terrain.json", terrain).string()});
  ASSERT_EQ(run.exit_code, 0) << run.errors;

  // The dome on the DEM's own grid (EPSG:4326, 1 arc-second cells), centred at 7.03833 E,
  // 46.36278 N: thickness 12 (1 - (r / 50 m)^2).
  runout::io::GridGeometry grid;
  grid.columns = 95;
  grid.rows = 61;
  grid.cell_width = grid.cell_height = 1.0 / 3600.0;
  grid.origin_x = 7.024861111111109;
  grid.origin_y = 46.365694444444458;
  const double lon0 = 7.03833, lat0 = 46.36278, radius = 50.0;
  const auto squared = [&](double lon, double lat) {
    const double east = (lon - lon0) * 111320.0 * std::cos(lat0 * M_PI / 180.0), north = (lat - lat0) * 110540.0;
    return (east * east + north * north) / (radius * radius);
  };
  runout::test::write_test_geotiff(folder / "dome.tif", grid, 4326, [&](double x, double y) { return 12.0 * (1.0 - squared(x, y)); },
                                   [&](double x, double y) { return squared(x, y) >= 1.0; });
  const json fill = {{"terrain", (folder / "terrain" / "terrain.h5").string()},
                     {"thickness", (folder / "dome.tif").string()},
                     {"dx_m", 5.0},
                     {"water_table", "dry"},
                     {"materials",
                      {{{"id", 0},
                        {"model", "drucker_prager"},
                        {"parameters", {{"young_modulus_pa", 10e6}, {"poisson_ratio", 0.3}, {"density_kg_m3", 1940.5}, {"friction_angle_deg", 30.0}}}}}},
                     {"output", (folder / "fill").string()}};
  run = runout::test::run_runout({"fill", "-c", write_json(folder / "fill.json", fill).string()});
  ASSERT_EQ(run.exit_code, 0) << run.errors;

  // The domain (local frame, origin 348000 E, 5134600 N of UTM 32N) covers the path with room.
  const json scene = {
      {"particles", (folder / "fill" / "particles.h5").string()},
      {"terrain", (folder / "terrain" / "terrain.h5").string()},
      {"output", (folder / "simulate").string()},
      {"basal_friction_deg", 25.0},
      {"domain_min_m", {850, 1250, 1050}},
      {"domain_max_m", {1250, 1750, 1400}},
      {"end_time_s", 180.0},
      {"snapshot_interval_s", 20.0}};
  run = runout::test::run_runout({"simulate", "-c", write_json(folder / "scene.json", scene).string()});
  ASSERT_EQ(run.exit_code, 0) << run.errors;
  const auto summary = json::parse(std::ifstream(folder / "simulate" / "simulate.json"));
  const auto& f = summary["figures"];
  std::cout << "La Frasse dome: " << summary["inputs"]["particles"]["particles"] << " particles, mean displacement "
            << f["displacement"]["mean_m"] << " m (largest " << f["displacement"]["max_m"] << " m), final speed "
            << f["final_max_speed_m_s"] << " m/s, final E_k " << f["final_kinetic_energy_J"] << " J, terrain violations "
            << f["terrain_violations"] << ", guard corrections " << f["terrain_corrections"] << ", departed " << f["departed_particles"]
            << ", " << f["steps"] << " steps\n";
  EXPECT_GT(f["displacement"]["mean_m"].get<double>(), 100.0) << "the mass must slide (it starts steeper than 25 deg)";
  EXPECT_LT(f["final_max_speed_m_s"].get<double>(), 0.01) << "and come to rest";
  EXPECT_EQ(f["terrain_violations"], 0);
  EXPECT_EQ(f["departed_particles"], 0);
  EXPECT_EQ(f["off_terrain_particle_steps"], 0);
  EXPECT_EQ(f["mass_kg"]["start"], f["mass_kg"]["end"]);
}

}  // namespace
