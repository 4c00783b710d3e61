// `runout simulate` through the real binary: a small Drucker-Prager column collapsing in a
// box writes every output; a run killed at an arbitrary moment (SIGKILL) resumes from its
// checkpoint and ends bit-identical to an uninterrupted run; bad input is a one-line error
// with exit code 2 and no output.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "runout/io/particle_file.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout_test_config.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/vtk_writer.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDx = 0.01, kDensity = 2650.0, kGravity = 9.81;

/// A column of nx x ny x nz particles at rest on z = 0 against the wall x = 0, with the
/// geostatic stress sigma_zz = -rho g (H - z), sigma_xx = sigma_yy = K0 sigma_zz.
void write_column(const fs::path& path, int nx, int ny, int nz, std::int32_t material = 0, double density = kDensity,
                  double water_density = 0.0) {
  runout::ParticleSet set;
  set.lattice_spacing = kDx;
  set.crs_wkt = runout::io::crs_wkt_from_epsg(32633);  // write_flat_terrain's, for the scenes over it
  const double height = nz * kDx, k0 = 0.5;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double z = (k + 0.5) * kDx;
        set.position.push_back({(i + 0.5) * kDx, (j + 0.5) * kDx, z});
        set.volume.push_back(kDx * kDx * kDx);
        set.mass.push_back(density * kDx * kDx * kDx);
        set.density.push_back(density);
        set.material.push_back(material);
        const double vertical = -density * kGravity * (height - z);
        set.stress.push_back({k0 * vertical, k0 * vertical, vertical, 0.0, 0.0, 0.0});
        set.pore_pressure.push_back(-water_density * kGravity * (height - z));
      }
  runout::io::write_particles_hdf5(path, set, "test");
}

/// The scene: the column in a channel [0, 0.3] x [0, 0.04] with free-slip walls.
json scene_config(const fs::path& particles, const fs::path& output, double end_time) {
  return {{"particles", particles.string()},
          {"output", output.string()},
          {"materials",
           {{{"id", 0},
             {"model", "drucker_prager"},
             {"parameters",
              {{"young_modulus_pa", 0.84e6}, {"poisson_ratio", 0.3}, {"density_kg_m3", kDensity}, {"friction_angle_deg", 30.0}}}}}},
          {"walls",
           {{{"point", {0, 0, 0}}, {"normal", {0, 0, 1}}},
            {{"point", {0, 0, 0}}, {"normal", {1, 0, 0}}},
            {{"point", {0.3, 0, 0}}, {"normal", {-1, 0, 0}}},
            {{"point", {0, 0, 0}}, {"normal", {0, 1, 0}}},
            {{"point", {0, 0.04, 0}}, {"normal", {0, -1, 0}}}}},
          {"domain_min_m", {0, 0, 0}},
          {"domain_max_m", {0.3, 0.04, 0.1}},
          {"end_time_s", end_time},
          {"snapshot_interval_s", end_time / 4}};
}

fs::path write_config(const fs::path& folder, const std::string& name, const json& config) {
  const fs::path path = folder / name;
  std::ofstream(path) << config.dump(2);
  return path;
}

TEST(RunoutSimulateApp, CollapsesAColumnAndWritesEverything) {
  const auto folder = runout::test::temp_path("simulate_app_good");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = scene_config(folder / "particles.h5", folder / "out", 0.1);
  config["relaxation_time_s"] = 0.02;
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  for (const auto& file : summary["files"]) EXPECT_TRUE(fs::exists(file.get<std::string>())) << file;
  // log, 5 snapshots, pvd, energy, walls, final particles, json
  EXPECT_EQ(summary["files"].size(), 11u);
  // E_k(t): a header and a sample every end_time / 1000 or every step of the run (not of the
  // relaxation), whichever is longer;
  // the peak in simulate.json is one of them.
  std::ifstream energy(folder / "out" / "energy.csv");
  std::string line;
  std::getline(energy, line);
  EXPECT_EQ(line, "time_s,kinetic_energy_J,max_speed_m_s");
  int rows = 0;
  double peak = 0.0;
  for (; std::getline(energy, line); ++rows) peak = std::max(peak, std::stod(line.substr(line.find(',') + 1)));
  const int steps = summary["figures"]["steps"].get<int>();
  EXPECT_GE(rows, 100);
  EXPECT_LE(rows, std::min(steps, 1000) + 2);
  EXPECT_GT(peak, 0.0);
  EXPECT_NEAR(summary["figures"]["peak_kinetic_energy"]["kinetic_energy_J"].get<double>(), peak, 1e-8 * peak);
  EXPECT_FALSE(fs::exists(folder / "out" / ".simulate-work")) << "the work folder must go once the run completes";
  const auto& figures = summary["figures"];
  EXPECT_NEAR(figures["time_s"].get<double>(), 0.1, 1e-12);
  // The density floor and who sits on it, by material and in all.
  const auto& material = summary["scene"]["materials"][0];
  EXPECT_EQ(material["density_floor_ratio"].get<double>(), 0.5);
  EXPECT_GT(material["density_floor_kg_m3"].get<double>(), 0.0);
  EXPECT_EQ(material["particles_at_density_floor_at_end"], figures["density_floor"]["particles_at_end"]);
  EXPECT_GE(figures["density_floor"]["share_of_particle_steps_at_a_bound"].get<double>(), 0.0);
  EXPECT_LE(figures["density_floor"]["share_of_particles_at_end"].get<double>(), 1.0);
  EXPECT_EQ(figures["mass_kg"]["start"], figures["mass_kg"]["end"]);
  // A column twice as high as wide with phi = 30 deg collapses: its front moves out.
  EXPECT_GT(figures["bounds_m"]["max"][0].get<double>(), 0.06 + kDx);
  EXPECT_GT(summary["relaxation"]["damping_per_s"].get<double>(), 0.0);
  const auto final_particles = runout::io::read_particles_hdf5(folder / "out" / "final_particles.h5");
  EXPECT_EQ(final_particles.size(), 6u * 4u * 8u);
  // The progress line shows step, simulated time, dt, rate and ETA.
  std::ifstream log(folder / "out" / "simulate.log");
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("ETA"), std::string::npos);
  EXPECT_NE(text.find("steps/s"), std::string::npos);
}

// end_at_rest: the column collapses within about 0.2 s and rests; asked to run 3 s, the run ends
// once its kinetic energy has stayed under 1% of its peak and its largest speed under 0.05 m/s
// for 0.05 s, with its last snapshot then, and says so in simulate.json.
TEST(RunoutSimulateApp, EndsWhenTheFlowIsAtRest) {
  const auto folder = runout::test::temp_path("simulate_app_rest");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = scene_config(folder / "particles.h5", folder / "out", 3.0);
  config["snapshot_interval_s"] = 0.1;
  config["end_at_rest"] = true;
  config["rest_speed_m_s"] = 0.05;
  config["rest_hold_s"] = 0.05;
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  const auto& rest = summary["end_at_rest"];
  ASSERT_TRUE(rest["ended_at_s"].is_number()) << rest.dump();
  const double ended = rest["ended_at_s"].get<double>();
  std::cout << "end_at_rest: ended at t = " << ended << " s of 3 s, " << summary["snapshots"] << " snapshots\n";
  EXPECT_LT(ended, 3.0);
  EXPECT_GT(ended, 0.05) << "after the hold at least";
  EXPECT_NEAR(summary["figures"]["time_s"].get<double>(), ended, 1e-12);
  EXPECT_LE(summary["figures"]["final_max_speed_m_s"].get<double>(), 0.05);
  const double peak = summary["figures"]["peak_kinetic_energy"]["kinetic_energy_J"].get<double>();
  EXPECT_LE(summary["figures"]["final_kinetic_energy_J"].get<double>(), 0.01 * peak);
  // The snapshots: every 0.1 s up to the rest, the last at it; none beyond.
  const auto collection = runout::io::read_pvd(folder / "out" / "snapshots.pvd");
  ASSERT_EQ(collection.size(), summary["snapshots"].get<std::size_t>());
  EXPECT_NEAR(collection.back().time_s, ended, 1e-8 * ended) << "the collection writes times to 9 digits";
  EXPECT_EQ(collection.size(), static_cast<std::size_t>(std::ceil(ended / 0.1 - 1e-9)) + 1);
  EXPECT_NE(result.errors.find("the run ends there (end_at_rest)"), std::string::npos) << result.errors;
}

// Energy balance, a conservation law every run checks: a column started at rest gains kinetic
// energy only from gravity's work (friction and plasticity take energy out), and no particle
// outruns free fall. A column whose stress is 100 times the geostatic one holds elastic energy
// it turns into motion at once (measured: 0.92 J at t = 4 ms, where gravity has done no work
// and the column's whole fall of m g H / 2 can release about 0.2 J): E_k beyond the work of
// gravity, reported as energy from nowhere (the audit's allowance of 5% of the work plus 1% of
// m g H covers the elastic energy of a geostatic start alone).
TEST(RunoutSimulateApp, EveryRunAuditsItsEnergyAgainstTheWorkOfGravity) {
  const auto folder = runout::test::temp_path("simulate_app_energy");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = scene_config(folder / "particles.h5", folder / "out", 0.1);
  auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto audit = json::parse(std::ifstream(folder / "out" / "simulate.json"))["figures"]["energy_audit"];
  EXPECT_GE(audit["samples_checked"].get<int>(), 100);
  EXPECT_FALSE(audit["kinetic_exceeds_gravity_work"].get<bool>()) << audit.dump();
  EXPECT_FALSE(audit["speed_exceeds_free_fall"].get<bool>()) << audit.dump();
  EXPECT_EQ(result.errors.find("energy from nowhere"), std::string::npos);

  auto particles = runout::io::read_particles_hdf5(folder / "particles.h5");
  for (auto& stress : particles.stress)
    for (double& component : stress) component *= 100.0;
  runout::io::write_particles_hdf5(folder / "stressed.h5", particles, "test");
  config = scene_config(folder / "stressed.h5", folder / "stressed", 0.1);
  result = runout::test::run_runout({"simulate", "-c", write_config(folder, "stressed.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto stressed = json::parse(std::ifstream(folder / "stressed" / "simulate.json"))["figures"]["energy_audit"];
  EXPECT_TRUE(stressed["kinetic_exceeds_gravity_work"].get<bool>()) << stressed.dump();
  EXPECT_NE(result.errors.find("energy from nowhere"), std::string::npos) << result.errors;
}

// Particle files that lie are refused as they are read, naming the particle and the field (a
// density of 0 had been blamed on /end_time_s, -2000 reported as "more than 2^31 cells", a mass
// of 1e300 as a divergence at step 1; and a positive pore pressure was accepted), and
// an initial state whose pore water carries more than the whole weight above it is refused.
TEST(RunoutSimulateApp, ParticleFilesThatLieAreRefusedNamingTheParticleAndTheField) {
  const auto folder = runout::test::temp_path("simulate_app_lies");
  write_column(folder / "particles.h5", 3, 2, 3);
  const auto good = runout::io::read_particles_hdf5(folder / "particles.h5");
  const auto out = folder / "out";
  const auto expect_refused = [&](const std::function<void(runout::ParticleSet&)>& lie, const std::vector<std::string>& fragments) {
    auto particles = good;
    lie(particles);
    runout::io::write_particles_hdf5(folder / "lie.h5", particles, "test");
    runout::test::expect_input_error(
        {"simulate", "-c", write_config(folder, "lie.json", scene_config(folder / "lie.h5", out, 0.01)).string()}, fragments, out);
  };
  expect_refused([](auto& p) { p.pore_pressure[4] = 5.0; }, {"particle 4: pore_pressure is 5", "<= 0 Pa"});
  expect_refused([](auto& p) { p.density[1] = 0.0; }, {"particle 1: density is 0", "above 0"});
  expect_refused([](auto& p) { p.density[1] = -2000.0; }, {"particle 1: density is -2000"});
  expect_refused([](auto& p) { p.stress[3][2] = -1e300; }, {"particle 3: stress zz is -1e+300", "1e12 Pa"});
  expect_refused([](auto& p) { p.mass[0] = 1e300; }, {"particle 0: mass is 1e+300", "density times its volume"});
  write_column(folder / "flooded.h5", 3, 2, 3, 0, kDensity, 3000.0);  // water heavier than the soil
  runout::test::expect_input_error(
      {"simulate", "-c", write_config(folder, "flooded.json", scene_config(folder / "flooded.h5", out, 0.01)).string()},
      {"carries a pore pressure of", "beyond its total vertical stress", "cannot be at rest"}, out);
}

// A collapsing column whose front runs past the domain's open face x = 0.07 m: the particles
// that leave are frozen where they left, flagged in final_particles.h5 and counted in
// simulate.json; a continuation from that file keeps them frozen, outside its domain.
TEST(RunoutSimulateApp, ParticlesLeavingTheDomainAreFlaggedAndStayFrozen) {
  const auto folder = runout::test::temp_path("simulate_app_departed");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = scene_config(folder / "particles.h5", folder / "out", 0.1);
  config["walls"].erase(2);  // no wall at x = 0.3
  config["domain_max_m"] = {0.07, 0.04, 0.1};
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto figures = json::parse(std::ifstream(folder / "out" / "simulate.json"))["figures"];
  const auto end = runout::io::read_particles_hdf5(folder / "out" / "final_particles.h5");
  ASSERT_EQ(end.departed.size(), end.size()) << "flags are written when any particle left";
  std::size_t departed = 0;
  for (std::size_t n = 0; n < end.size(); ++n) {
    if (!end.has_departed(n)) continue;
    ++departed;
    EXPECT_GT(end.position[n][0], 0.07) << "frozen just past the open face";
  }
  EXPECT_GT(departed, 0u);
  EXPECT_EQ(figures["departed"]["particles"].get<std::size_t>(), departed);
  EXPECT_EQ(figures["departed_particles"].get<std::size_t>(), departed);
  EXPECT_NEAR(figures["departed"]["volume_m3"].get<double>(), static_cast<double>(departed) * kDx * kDx * kDx, 1e-15);
  EXPECT_EQ(figures["particles_outside_domain"], 0) << "the departed are counted apart";
  EXPECT_NE(result.errors.find("left the domain"), std::string::npos) << result.errors;

  json more = config;
  more.erase("materials");  // final_particles.h5 carries its table
  more["particles"] = (folder / "out" / "final_particles.h5").string();
  more["output"] = (folder / "more").string();
  more["end_time_s"] = 0.02;
  more["snapshot_interval_s"] = 0.01;
  const auto again = runout::test::run_runout({"simulate", "-c", write_config(folder, "more.json", more).string()});
  ASSERT_EQ(again.exit_code, 0) << again.errors;
  const auto later = runout::io::read_particles_hdf5(folder / "more" / "final_particles.h5");
  for (std::size_t n = 0; n < end.size(); ++n)
    if (end.has_departed(n)) {
      EXPECT_TRUE(later.has_departed(n)) << n;
      for (int d = 0; d < 3; ++d) EXPECT_EQ(later.position[n][d], end.position[n][d]) << n;
    }
}

TEST(RunoutSimulateApp, ResumesAKilledRunBitIdentically) {
  const auto folder = runout::test::temp_path("simulate_app_resume");
  write_column(folder / "particles.h5", 6, 4, 8);
  json reference = scene_config(folder / "particles.h5", folder / "reference", 0.2);
  ASSERT_EQ(runout::test::run_runout({"--threads", "1", "simulate", "-c", write_config(folder, "reference.json", reference).string()}).exit_code, 0);

  json config = scene_config(folder / "particles.h5", folder / "out", 0.2);
  config["checkpoint_interval_s"] = 0.05;
  const fs::path path = write_config(folder, "scene.json", config);
  const std::vector<std::string> arguments = {"--threads", "1", "simulate", "-c", path.string()};
  ASSERT_TRUE(runout::test::kill_when_exists(arguments, folder / "out" / ".simulate-work" / "checkpoint.h5", std::chrono::milliseconds(120)))
      << "the run finished before it could be killed; lengthen it";
  EXPECT_FALSE(fs::exists(folder / "out" / "simulate.json")) << "a killed run must leave no summary";
  const auto resumed = runout::test::run_runout(arguments);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  EXPECT_GT(summary["resumed_from_s"].get<double>(), 0.0);

  const auto a = runout::io::read_particles_hdf5(folder / "reference" / "final_particles.h5");
  const auto b = runout::io::read_particles_hdf5(folder / "out" / "final_particles.h5");
  ASSERT_EQ(a.size(), b.size());
  std::size_t differences = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differences += a.position[i] != b.position[i] || a.stress[i] != b.stress[i] || a.density[i] != b.density[i];
  EXPECT_EQ(differences, 0u);
  const auto reference_summary = json::parse(std::ifstream(folder / "reference" / "simulate.json"));
  EXPECT_EQ(summary["figures"]["steps"], reference_summary["figures"]["steps"]);
}

TEST(RunoutSimulateApp, BadInputsGiveOneLineErrorsAndNoOutput) {
  const auto folder = runout::test::temp_path("simulate_app_bad");
  write_column(folder / "particles.h5", 3, 2, 3);
  write_column(folder / "material7.h5", 3, 2, 3, 7);
  const auto out = folder / "out";
  const auto expect_error = [&](const json& config, const std::vector<std::string>& fragments) {
    const auto path = write_config(folder, "bad.json", config);
    runout::test::expect_input_error({"simulate", "-c", path.string()}, fragments, out);
  };
  const json good = scene_config(folder / "particles.h5", out, 0.01);
  json config = good;
  config["particles"] = (folder / "material7.h5").string();
  expect_error(config, {"/materials", "material id 7"});
  config = good;
  config["walls"][0]["normal"] = {0, 0, 0};
  expect_error(config, {"/walls/0/normal", "zero"});
  config = good;
  config["walls"][1]["point"] = {0.02, 0, 0};
  expect_error(config, {"behind wall 1"});
  config = good;
  config["materials"][0]["parameters"]["friction_angle_deg"] = 95;
  expect_error(config, {"/materials/0", "friction_angle_deg"});
  config = good;
  config["materials"][0]["model"] = "mohr_coulomb_typo";
  expect_error(config, {"/materials/0", "not recognized"});
  config = good;
  config["domain_max_m"] = {0.3, 0.04};
  expect_error(config, {"/domain_max_m", "3 numbers"});
  config = good;
  config["end_time_s"] = -1;
  expect_error(config, {"/end_time_s"});
  config = good;
  config["particles"] = (folder / "missing.h5").string();
  expect_error(config, {"missing.h5"});
  config = good;
  config["walls"][0]["slip"] = "sticky";
  expect_error(config, {"/walls/0/slip", "sticky"});
  // Settings no run can finish: refused before any work, naming the key.
  config = good;
  config["end_time_s"] = 1e308;
  config["snapshot_interval_s"] = 1e307;
  expect_error(config, {"/end_time_s", "steps", "more than 1e+09"});
  config = good;
  config["cfl"] = 1e-300;
  expect_error(config, {"/end_time_s", "steps", "raise cfl"});
  config = good;
  config["snapshot_interval_s"] = 1e-9;
  expect_error(config, {"/snapshot_interval_s", "snapshots", "at most 1e+05"});
  config = good;
  config["domain_min_m"] = {-1e7, -1e7, 0};
  expect_error(config, {"/domain_min_m", "1000 km"});
  config = good;
  config["domain_min_m"] = {-1e308, 0, 0};
  expect_error(config, {"/domain_min_m", "1000 km"});
  config = good;
  config["domain_min_m"] = {-5e3, -5e3, 0};  // 1e6 x 1e6 wall sites a layer at dx 1 cm
  expect_error(config, {"GB", "coarsen"});
  config = good;
  config["materials"][0]["density_floor_ratio"] = 1.5;
  expect_error(config, {"/materials/0/density_floor_ratio", "(0, 1]"});
  // Hand-made particles of 2650 kg/m^3 under a material of 2000: another soil, refused.
  config = good;
  config["materials"][0]["parameters"]["density_kg_m3"] = 2000.0;
  expect_error(config, {"mean density of 2650 kg/m^3", "more than 2% from the 2000 kg/m^3", "drucker_prager"});
}

TEST(RunoutSimulateApp, RefusesToResumeAnotherConfiguration) {
  const auto folder = runout::test::temp_path("simulate_app_mismatch");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = scene_config(folder / "particles.h5", folder / "out", 0.3);
  config["checkpoint_interval_s"] = 0.05;
  const std::vector<std::string> arguments = {"simulate", "-c", write_config(folder, "scene.json", config).string()};
  ASSERT_TRUE(runout::test::kill_when_exists(arguments, folder / "out" / ".simulate-work" / "checkpoint.h5", std::chrono::milliseconds(0)));
  config["cfl"] = 0.1;
  const auto changed = runout::test::run_runout({"simulate", "-c", write_config(folder, "changed.json", config).string()});
  EXPECT_EQ(changed.exit_code, 2);
  EXPECT_NE(changed.errors.find("resume = false"), std::string::npos) << changed.errors;
  // resume = false discards the interrupted run and starts afresh.
  config["resume"] = false;
  config["end_time_s"] = 0.02;
  config["snapshot_interval_s"] = 0.01;
  const auto fresh = runout::test::run_runout({"simulate", "-c", write_config(folder, "fresh.json", config).string()});
  EXPECT_EQ(fresh.exit_code, 0) << fresh.errors;
  EXPECT_TRUE(json::parse(std::ifstream(folder / "out" / "simulate.json"))["resumed_from_s"].is_null());
}

/// A flat terrain at height `z` over local [-0.2, 0.5] x [-0.2, 0.25], origin (0, 0, 0).
fs::path write_flat_terrain(const fs::path& folder, double z) {
  const auto mesh = runout::test::grid_mesh(-0.2, -0.2, 14, 9, 0.05, [z](double, double) { return z; }, {0.0, 0.0, 0.0}, 32633);
  runout::io::write_terrain_hdf5(folder / "terrain.h5", mesh, "test");
  return folder / "terrain.h5";
}

json terrain_config(const fs::path& particles, const fs::path& terrain, const fs::path& output) {
  json config = scene_config(particles, output, 0.05);
  config.erase("walls");
  config["terrain"] = terrain.string();
  config["domain_min_m"] = {-0.1, -0.1, -0.1};
  config["domain_max_m"] = {0.4, 0.14, 0.2};
  return config;
}

// A stage owns its output folder: a shorter run into the folder of a longer one leaves none of
// the longer one's snapshots (they had been left, and post read them as the new run's: its
// maximum speed came from the old run); post reads only the snapshots the summary lists
// (tests/apps/runout_post_app_test.cpp).
TEST(RunoutSimulateApp, AShorterRunLeavesNoneOfTheLongerOnesSnapshots) {
  const auto folder = runout::test::temp_path("simulate_app_stale");
  write_column(folder / "particles.h5", 6, 4, 8);
  json longer = scene_config(folder / "particles.h5", folder / "out", 0.2);
  longer["snapshot_interval_s"] = 0.02;  // 11 snapshots
  ASSERT_EQ(runout::test::run_runout({"--threads", "1", "simulate", "-c", write_config(folder, "long.json", longer).string()}).exit_code, 0);
  ASSERT_TRUE(fs::exists(folder / "out" / "snapshot_0010.vtu"));
  json shorter = scene_config(folder / "particles.h5", folder / "out", 0.02);
  shorter["snapshot_interval_s"] = 0.01;  // 3 snapshots
  const auto result = runout::test::run_runout({"--threads", "1", "simulate", "-c", write_config(folder, "short.json", shorter).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  std::size_t snapshots = 0;
  for (const auto& entry : fs::directory_iterator(folder / "out"))
    snapshots += entry.path().filename().string().rfind("snapshot_", 0) == 0 && entry.path().extension() == ".vtu";
  EXPECT_EQ(snapshots, 3u);
  EXPECT_FALSE(fs::exists(folder / "out" / "snapshot_0010.vtu"));
  // What post reads as the run's snapshots: those its summary lists.
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  std::size_t listed = 0;
  for (const auto& file : summary["files"]) listed += file.get<std::string>().find("snapshot_") != std::string::npos;
  EXPECT_EQ(listed, 3u);
}

TEST(RunoutSimulateApp, RunsOnATerrainWithoutLeaks) {
  const auto folder = runout::test::temp_path("simulate_app_terrain");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = terrain_config(folder / "particles.h5", write_flat_terrain(folder, 0.0), folder / "out");
  config["relaxation_time_s"] = 0.01;  // the run then starts from the relaxation's particles, its terrain walls among them
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  EXPECT_EQ(summary["figures"]["terrain_violations"], 0);
  EXPECT_EQ(summary["scene"]["terrain_walls"], "near_flow");
  EXPECT_GT(summary["scene"]["terrain_wall_particles"].get<int>(), 0);
  EXPECT_EQ(summary["inputs"]["terrain"]["triangles"], 14 * 9 * 2);
  EXPECT_EQ(summary["figures"]["mass_kg"]["start"], summary["figures"]["mass_kg"]["end"]);
}

// The dilatancy model of Liang et al. (2017) in a scene of particles made without the fill stage
// (no material table in the file, so the scene gives it): the relaxation runs its drained
// variant, and the snapshots carry the quantities it derives.
TEST(RunoutSimulateApp, RunsTheDilatancyModelAndWritesItsFields) {
  const auto folder = runout::test::temp_path("simulate_app_dilatancy");
  const double m0 = 0.6, density = 2650.0 * m0 + 1000.0 * (1.0 - m0);  // Eq. 11
  write_column(folder / "particles.h5", 6, 4, 8, 0, density, 1000.0);
  json config = scene_config(folder / "particles.h5", folder / "out", 0.004);
  config["materials"] = {{{"id", 0}, {"model", "liang2017_dilatancy"}, {"parameters", {{"initial_solid_fraction", m0}}}}};
  config["relaxation_time_s"] = 0.002;
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  EXPECT_EQ(result.errors.find("reference density"), std::string::npos) << "rho0 of m0 = 0.6 is the particles' density";
  std::ifstream snapshot(folder / "out" / "snapshot_0004.vtu", std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(snapshot)), std::istreambuf_iterator<char>());
  for (const char* field : {"tan_psi", "effective_mean_stress_Pa", "Kt_Pa", "pore_pressure_Pa", "solid_fraction"})
    EXPECT_NE(text.find(std::string("Name=\"") + field + "\""), std::string::npos) << field;
  const auto final_particles = runout::io::read_particles_hdf5(folder / "out" / "final_particles.h5");
  double lowest = 0.0;
  for (const double u : final_particles.pore_pressure) lowest = std::min(lowest, u);
  EXPECT_LT(lowest, -0.5 * 1000.0 * kGravity * 8 * kDx) << "the pore pressure is carried through";

  // The table goes on with the particles: a continuation from final_particles.h5 runs with it,
  // and a second table for them is refused (one home for each parameter).
  EXPECT_EQ(json::parse(final_particles.material_table)[0]["parameters"]["initial_solid_fraction"], m0);
  json continuation = config;
  continuation["particles"] = (folder / "out" / "final_particles.h5").string();
  continuation["output"] = (folder / "continued").string();
  runout::test::expect_input_error({"simulate", "-c", write_config(folder, "again.json", continuation).string()},
                                   {"/materials", "carry the material table", "give the materials to fill"}, folder / "continued");

  // A material m0 that contradicts the particles' (their density and stress were made for it)
  // is an input error naming both densities: rho_s m0 + rho_w (1 - m0) is 1990 kg/m^3 at the
  // particles' m0 = 0.6 and 1940.5 at 0.57, 2.5% apart (the particles carry no m0 of their own).
  config["materials"][0]["parameters"]["initial_solid_fraction"] = 0.57;
  config["output"] = (folder / "bad_out").string();
  const auto path = write_config(folder, "bad.json", config);
  runout::test::expect_input_error({"simulate", "-c", path.string()}, {"mean density of 1990", "more than 2% from the 1940 kg/m^3"},
                                   folder / "bad_out");
}

/// A GeoJSON square [x0, x1] x [y0, y1] in UTM 33N (the test terrain's CRS).
fs::path write_square(const fs::path& path, double x0, double x1, double y0, double y1) {
  const json square = {{"type", "FeatureCollection"},
                       {"crs", {{"type", "name"}, {"properties", {{"name", "urn:ogc:def:crs:EPSG::32633"}}}}},
                       {"features",
                        {{{"type", "Feature"},
                          {"properties", json::object()},
                          {"geometry", {{"type", "Polygon"}, {"coordinates", {{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, {x0, y0}}}}}}}}}};
  std::ofstream(path) << square.dump();
  return path;
}

TEST(RunoutSimulateApp, TakesFrictionZonesFromPolygons) {
  const auto folder = runout::test::temp_path("simulate_app_zones");
  write_column(folder / "particles.h5", 6, 4, 8);
  json config = terrain_config(folder / "particles.h5", write_flat_terrain(folder, 0.0), folder / "out");
  config["friction_zones"] = {{{"polygons", write_square(folder / "zone.geojson", -0.05, 0.1, -0.05, 0.1).string()},
                               {"basal_friction_deg", 40.0}}};
  const auto result = runout::test::run_runout({"simulate", "-c", write_config(folder, "scene.json", config).string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;
  const auto summary = json::parse(std::ifstream(folder / "out" / "simulate.json"));
  ASSERT_EQ(summary["inputs"]["friction_zones"].size(), 1u);
  EXPECT_NEAR(summary["inputs"]["friction_zones"][0]["basal_friction_deg"].get<double>(), 40.0, 1e-12);

  const auto out = folder / "bad_out";
  config["output"] = out.string();
  const auto expect_error = [&](const json& bad, const std::vector<std::string>& fragments) {
    runout::test::expect_input_error({"simulate", "-c", write_config(folder, "bad.json", bad).string()}, fragments, out);
  };
  json bad = config;
  bad["friction_zones"][0]["polygons"] = (folder / "missing.geojson").string();
  expect_error(bad, {"missing.geojson"});
  bad = config;
  bad["friction_zones"][0]["basal_friction_deg"] = 95.0;
  expect_error(bad, {"/friction_zones/0/basal_friction_deg", "outside (0, 90)"});
  bad = config;
  bad["friction_zones"][0]["friction"] = 20.0;
  expect_error(bad, {"/friction_zones/0", "friction"});
  bad = config;
  bad["friction_zones"][0]["basal_friction_weakened_deg"] = 20.0;
  expect_error(bad, {"/friction_zones/0/weakening_speed_m_s"});
}

TEST(RunoutSimulateApp, BadTerrainInputsGiveOneLineErrors) {
  const auto folder = runout::test::temp_path("simulate_app_terrain_bad");
  write_column(folder / "particles.h5", 6, 4, 8);
  const auto out = folder / "out";
  const auto expect_error = [&](const json& config, const std::vector<std::string>& fragments) {
    const auto path = write_config(folder, "bad.json", config);
    runout::test::expect_input_error({"simulate", "-c", path.string()}, fragments, out);
  };
  const fs::path terrain = write_flat_terrain(folder, 0.0);
  expect_error(terrain_config(folder / "particles.h5", folder / "missing.h5", out), {"missing.h5"});
  std::ofstream(folder / "corrupt.h5") << "this is not an HDF5 file";
  expect_error(terrain_config(folder / "particles.h5", folder / "corrupt.h5", out), {"corrupt.h5"});
  // A terrain 5 cm up: the lowest five layers (5 x 24 particles) start below it.
  fs::create_directories(folder / "high");
  expect_error(terrain_config(folder / "particles.h5", write_flat_terrain(folder / "high", 0.05), out),
               {"120 particles start below", "first: particle 0"});
  json config = terrain_config(folder / "particles.h5", terrain, out);
  config["basal_friction_deg"] = 95;
  expect_error(config, {"/basal_friction_deg"});
  config["basal_friction_deg"] = 0;
  expect_error(config, {"/basal_friction_deg"});
  config = terrain_config(folder / "particles.h5", terrain, out);
  config["basal_friction_weakened_deg"] = 25;
  expect_error(config, {"/weakening_speed_m_s"});
  config.erase("terrain");
  expect_error(config, {"terrain or walls"});
  // Particles filled in one CRS on a terrain of another.
  auto particles = runout::io::read_particles_hdf5(folder / "particles.h5");
  particles.crs_wkt = runout::io::crs_wkt_from_epsg(32649);
  runout::io::write_particles_hdf5(folder / "utm49.h5", particles, "test");
  expect_error(terrain_config(folder / "utm49.h5", terrain, out), {"utm49.h5", "UTM zone 49N", "UTM zone 33N", "fill the particles on this terrain"});
}

}  // namespace
