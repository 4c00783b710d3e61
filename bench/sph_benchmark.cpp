// SPH solver throughput: the 3D Drucker-Prager column collapse (a x a x 2a, phi = 30 deg,
// c = 0, on a bed of wall particles) at about 1e4, 1e5 and 1e6 particles, h = 1.2 dx (about 58
// neighbours with the cubic spline), OpenMP threads as the environment sets them. Each size
// runs in its own process (this program re-executed with --child) so that its peak memory is
// its own. Reports particle-steps per second (soil particles x steps / wall time of the steps),
// the neighbour count, the share of time per phase, bytes per particle, and the cost of one
// neighbour-list build (cells, reordering, lists) in steps: the timed steps reuse the lists
// (Verlet skin), so the search share of a real run is that cost over its rebuild interval.
//
// With --model liang2017_dilatancy the column is the saturated fill of Liang et al. (2017),
// Table 1 (hydrostatic pore pressure), so the constitutive share of the paper's model shows.
//
// With --gradient plain the kernel gradient is left uncorrected (the solver's default corrects
// it, docs/sph.md), for the cost of the correction; --last-good-state-interval sets how often the
// solver copies its state to undo a step that leaves a NaN (0: never), for the cost of the copies.
//
//   runout_bench_sph [--sizes 17,37,79] [--steps 200,50,10] [--model drucker_prager|liang2017_dilatancy]
//                    [--gradient corrected|plain] [--last-good-state-interval 10]

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "runout/material/dilatancy_model.hpp"
#include "runout/material/drucker_prager.hpp"
#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"

namespace {

int child(int n, int steps, const std::string& report, const std::string& model, const std::string& gradient,
          const std::string& last_good_interval) {
  constexpr double kDx = 0.01;
  const runout::material::DruckerPrager drucker_prager(runout::material::bulk_from_young(5e6, 0.3),
                                                       runout::material::shear_from_young(5e6, 0.3), 2000.0,
                                                       30.0 * 3.141592653589793 / 180.0, 0.0);
  const runout::material::DilatancyModel dilatancy(runout::material::DilatancyParameters{});
  const bool saturated = model == runout::material::DilatancyModel::kMethodName;
  const runout::material::ConstitutiveModel& soil = saturated ? static_cast<const runout::material::ConstitutiveModel&>(dilatancy)
                                                              : drucker_prager;
  const double kRho = soil.reference_density();
  runout::sph::Particles particles;
  for (int k = 0; k < 2 * n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double z = (k + 0.5) * kDx;
        const double vertical = -kRho * 9.81 * (2 * n * kDx - z);
        runout::material::Matrix3 stress = runout::material::Matrix3::Zero();
        stress(0, 0) = stress(1, 1) = 0.5 * vertical;
        stress(2, 2) = vertical;
        const double pore = saturated ? -1000.0 * 9.81 * (2 * n * kDx - z) : 0.0;
        particles.add_soil({(i + 0.5) * kDx, (j + 0.5) * kDx, z}, kRho * kDx * kDx * kDx, kRho, stress, 0, pore);
      }
  for (int k = -3; k < 0; ++k)
    for (int j = -n; j < 2 * n; ++j)
      for (int i = -n; i < 2 * n; ++i)
        particles.add_wall({(i + 0.5) * kDx, (j + 0.5) * kDx, (k + 0.5) * kDx}, kRho * kDx * kDx * kDx, kRho, 0);
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.2 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.velocity_gradient_correction = gradient == "corrected";
  settings.last_good_state_interval = static_cast<unsigned>(std::stoi(last_good_interval));
  const std::size_t soil_count = static_cast<std::size_t>(n) * n * 2 * n;
  runout::sph::Solver solver(std::move(particles), {&soil}, {{{0, 0, 0}, {0, 0, 1}, false}}, settings);
  solver.step();  // start-up: first lists and rates
  const auto warm = solver.status().timings;
  const auto start = std::chrono::steady_clock::now();
  for (int s = 0; s < steps; ++s) solver.step();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& t = solver.status().timings;
  const double phases[6] = {t.neighbour_search - warm.neighbour_search, t.deformation - warm.deformation,
                            t.constitutive - warm.constitutive, t.walls - warm.walls, t.momentum - warm.momentum,
                            t.integration - warm.integration};
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const nlohmann::json result = {{"soil_particles", soil_count},
                                 {"all_particles", solver.particles().size()},
                                 {"steps", steps},
                                 {"seconds", seconds},
                                 {"particle_steps_per_s", static_cast<double>(soil_count) * steps / seconds},
                                 {"mean_neighbours", solver.status().mean_neighbours},
                                 {"phases_s", phases},
                                 {"rebuilds", solver.status().neighbour_rebuilds},
                                 {"first_build_s", warm.neighbour_search},
                                 {"peak_rss_bytes", static_cast<double>(usage.ru_maxrss) * 1024.0},
                                 {"model", model},
                                 {"gradient", gradient},
                                 {"last_good_state_interval", last_good_interval},
                                 {"threads", std::getenv("OMP_NUM_THREADS") ? std::getenv("OMP_NUM_THREADS") : "default"}};
  std::ofstream(report) << result.dump() << "\n";
  return 0;
}

std::vector<int> parse_list(const std::string& text) {
  std::vector<int> values;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) values.push_back(std::stoi(item));
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 8 && std::string(argv[1]) == "--child")
    return child(std::stoi(argv[2]), std::stoi(argv[3]), argv[4], argv[5], argv[6], argv[7]);
  std::vector<int> sizes = {17, 37, 79}, steps = {200, 50, 10};
  std::string model = runout::material::DruckerPrager::kMethodName;
  std::string gradient = "corrected";  // the solver's default
  std::string last_good_interval = "10";  // the solver's default
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::cout << "runout_bench_sph [--sizes 17,37,79] [--steps 200,50,10] [--model drucker_prager|liang2017_dilatancy]\n"
                   "                 [--gradient corrected|plain] [--last-good-state-interval 10]\n"
                   "  --sizes     column edge a in particles (a x a x 2a soil particles), one run each\n"
                   "  --steps     timed steps per size\n"
                   "  --model     the soil's constitutive model\n"
                   "  --gradient  the kernel gradient: Bonet-Lok corrected (the solver's default) or plain\n"
                   "  --last-good-state-interval  steps between the copies of the state a NaN is undone to\n"
                   "              (0: none; the solver's default 10)\n";
      return 0;
    }
  if (argc % 2 == 0) {
    std::cerr << "runout_bench_sph: " << argv[argc - 1] << " needs a value (--help lists the options)\n";
    return 2;
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--sizes") sizes = parse_list(argv[i + 1]);
    else if (flag == "--steps") steps = parse_list(argv[i + 1]);
    else if (flag == "--model") model = argv[i + 1];
    else if (flag == "--gradient") gradient = argv[i + 1];
    else if (flag == "--last-good-state-interval") last_good_interval = argv[i + 1];
    else {
      std::cerr << "runout_bench_sph: unknown flag " << flag << "\n";
      return 2;
    }
  }
  if (model != runout::material::DruckerPrager::kMethodName && model != runout::material::DilatancyModel::kMethodName) {
    std::cerr << "runout_bench_sph: --model must be drucker_prager or liang2017_dilatancy\n";
    return 2;
  }
  if (gradient != "corrected" && gradient != "plain") {
    std::cerr << "runout_bench_sph: --gradient must be corrected or plain\n";
    return 2;
  }
  if (last_good_interval.empty() || last_good_interval.size() > 6 ||
      last_good_interval.find_first_not_of("0123456789") != std::string::npos) {
    std::cerr << "runout_bench_sph: --last-good-state-interval must be a whole number of steps\n";
    return 2;
  }
  if (steps.size() != sizes.size()) {
    std::cerr << "runout_bench_sph: --steps needs one count per size\n";
    return 2;
  }
  const std::filesystem::path work = std::filesystem::temp_directory_path() / "runout_bench_sph";
  std::filesystem::create_directories(work);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::printf("| soil particles | all (with bed) | neighbours | steps | particle-steps/s | search | deformation | constitutive | walls | momentum | other | bytes/particle | cost vs 1e4 | one list build / one step |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  double first_cost = 0.0;
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const std::string report = (work / ("run_" + std::to_string(sizes[k]) + ".json")).string();
    const auto run = runout::bench::run_process({self, "--child", std::to_string(sizes[k]), std::to_string(steps[k]), report, model, gradient, last_good_interval},
                                                work / ("run_" + std::to_string(sizes[k]) + ".log"));
    if (run.exit_code != 0) {
      std::cerr << "runout_bench_sph: size " << sizes[k] << " failed\n";
      return 1;
    }
    const auto r = nlohmann::json::parse(std::ifstream(report));
    const double total = r["seconds"].get<double>();
    const auto& ph = r["phases_s"];
    const double cost = 1.0 / r["particle_steps_per_s"].get<double>();
    if (first_cost == 0.0) first_cost = cost;
    std::printf("| %.0f | %.0f | %.1f | %d | %.3g | %.0f%% | %.0f%% | %.0f%% | %.0f%% | %.0f%% | %.0f%% | %.0f | %.2f | %.2f |\n",
                r["soil_particles"].get<double>(), r["all_particles"].get<double>(), r["mean_neighbours"].get<double>(), steps[k],
                r["particle_steps_per_s"].get<double>(), 100 * ph[0].get<double>() / total, 100 * ph[1].get<double>() / total,
                100 * ph[2].get<double>() / total, 100 * ph[3].get<double>() / total, 100 * ph[4].get<double>() / total,
                100 * ph[5].get<double>() / total, r["peak_rss_bytes"].get<double>() / r["all_particles"].get<double>(),
                cost / first_cost, r["first_build_s"].get<double>() / (total / steps[k]));
  }
  return 0;
}
