// Killed runs over terrain resume bit for bit. The Shenzhen-like site's fill (dx 30 m, the
// dilatancy model of Liang et al. 2017, basal friction with velocity weakening, a relaxation
// phase before the run) is simulated once without interruption and once under repeated
// SIGKILLs at random moments (seeded), with a checkpoint every 20 ms of wall time so that
// kills land inside checkpoint writes as well as between them, in the relaxation, the run and
// the publication. Rerun after each kill, the run must end with every output byte-identical
// to the uninterrupted one at the same thread count: energy.csv, every snapshot, the walls
// and the final particles.

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "runout/io/particle_file.hpp"
#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string contents(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

TEST(RunoutKill, KilledRunsOverTerrainResumeBitForBit) {
  const auto folder = runout::test::temp_path("kill_over_terrain");
  const auto run = [](const std::vector<std::string>& arguments) {
    const auto result = runout::test::run_runout(arguments);
    EXPECT_EQ(result.exit_code, 0) << result.errors;
    return result.exit_code == 0;
  };
  ASSERT_TRUE(run({"site", "--cell-size-m", "25", "-o", (folder / "site").string()}));
  ASSERT_TRUE(run({"terrain", "--dem", (folder / "site" / "bedrock.tif").string(), "--tolerance-m", "2", "-o", (folder / "terrain").string()}));
  const json material = json::parse(std::ifstream(runout::test::source_path("data/materials/shenzhen_landfill.json")));
  ASSERT_TRUE(run({"fill", "--terrain", (folder / "terrain" / "terrain.h5").string(), "--thickness",
                   (folder / "site" / "fill_thickness.tif").string(), "--dx-m", "30", "--materials", json::array({material}).dump(), "-o",
                   (folder / "fill").string()}));
  const auto config = [&](const std::string& output) {
    const json scene = {{"particles", (folder / "fill" / "particles.h5").string()},
                        {"terrain", (folder / "terrain" / "terrain.h5").string()},
                        {"output", (folder / output).string()},
                        {"basal_friction_deg", 30.0},
                        {"basal_friction_weakened_deg", 25.0},
                        {"weakening_speed_m_s", 1.0},
                        {"relaxation_time_s", 0.5},
                        {"end_time_s", 12.0},
                        {"snapshot_interval_s", 1.0},
                        {"checkpoint_interval_s", 0.02}};
    const fs::path path = folder / (output + ".json");
    std::ofstream(path) << scene.dump(2);
    return std::vector<std::string>{"--threads", "2", "simulate", "-c", path.string()};
  };
  const auto started = std::chrono::steady_clock::now();
  ASSERT_TRUE(run(config("reference")));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  const auto arguments = config("killed");
  std::mt19937 random(20261216);
  // Each rerun resumes and goes on for a while before its kill: a fifth of the reference's
  // wall time at most, so that several kills land before one run gets to the end even when
  // the machine's load changes between the reference and the reruns.
  std::uniform_real_distribution<double> moment(0.0, 0.2 * wall);
  int kills = 0;
  for (int attempt = 0; attempt < 20; ++attempt) {
    const auto delay = std::chrono::milliseconds(static_cast<long>(1000.0 * moment(random)));
    if (!runout::test::kill_when_exists(arguments, folder / "fill" / "particles.h5", delay)) break;  // it finished first
    ++kills;
  }
  EXPECT_GE(kills, 2) << "too few kills landed; the reference took " << wall << " s";
  if (!fs::exists(folder / "killed" / "simulate.json")) {
    ASSERT_TRUE(run(arguments));
  }

  const fs::path reference = folder / "reference", killed = folder / "killed";
  const json summary = json::parse(std::ifstream(killed / "simulate.json"));
  EXPECT_GT(summary.value("resumed_from_s", 0.0), 0.0) << "the last run must have resumed from a checkpoint";
  EXPECT_EQ(contents(reference / "energy.csv"), contents(killed / "energy.csv"));
  EXPECT_EQ(contents(reference / "walls.vtu"), contents(killed / "walls.vtu"));
  int snapshots = 0;
  for (const auto& entry : fs::directory_iterator(reference))
    if (entry.path().extension() == ".vtu" && entry.path().filename().string().rfind("snapshot_", 0) == 0) {
      ++snapshots;
      EXPECT_EQ(contents(entry.path()), contents(killed / entry.path().filename())) << entry.path().filename();
    }
  EXPECT_EQ(snapshots, 13);
  const auto a = runout::io::read_particles_hdf5(reference / "final_particles.h5");
  const auto b = runout::io::read_particles_hdf5(killed / "final_particles.h5");
  ASSERT_EQ(a.size(), b.size());
  std::size_t differences = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differences += a.position[i] != b.position[i] || a.stress[i] != b.stress[i] || a.density[i] != b.density[i] ||
                   a.pore_pressure[i] != b.pore_pressure[i];
  EXPECT_EQ(differences, 0u) << "of " << a.size() << " particles, after " << kills << " kills";
  for (const auto& entry : fs::recursive_directory_iterator(killed))
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  std::cout << "kill test: " << kills << " kills over a run of " << wall << " s; outputs identical\n";
}

}  // namespace
