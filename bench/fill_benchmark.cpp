// Fill-stage benchmark: 1e5, 1e6 and 1e7 particles in a 20 m thick layer over a synthetic
// terrain, each a separate `runout fill` process so that wall time and peak memory (wait4's
// ru_maxrss) cover the whole stage: reading the terrain and the raster, filling, writing
// particles.h5 (VTK output off, then on). Memory is reported per particle beyond the output
// arrays (116 bytes a particle) and beyond a baseline run of ~20,000 particles measured in the
// same session (the process with its libraries loaded).
//
//   runout_bench_fill [--work DIR] [--counts 1e5,1e6,1e7]

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "runout/core/triangle_mesh.hpp"
#include "bench_support.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"
#include "runout/io/terrain_file.hpp"

namespace {

namespace fs = std::filesystem;

constexpr double kBytesPerParticle = 3 * 8 + 4 * 8 + 4 + 6 * 8 + 8;  // ParticleSet arrays: 116 B
constexpr double kThickness = 20.0;                                   // [m]
constexpr double kSide = 707.1;                                       // layer side [m]: 1e7 particles at dx = 1 m

}  // namespace

int main(int argc, char** argv) {
  fs::path work = fs::temp_directory_path() / "runout_bench_fill";
  std::vector<double> counts = {1e5, 1e6, 1e7};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--work") work = argv[i + 1];
    else if (flag == "--counts") {
      counts.clear();
      std::stringstream list(argv[i + 1]);
      for (std::string item; std::getline(list, item, ',');) counts.push_back(std::stod(item));
    } else {
      std::cerr << "runout_bench_fill: unknown flag " << flag << "\n";
      return 2;
    }
  }
  fs::create_directories(work);

  // Terrain: 1 km square, rolling surface, 5 m triangles (80,000 of them).
  runout::TriangleMesh mesh;
  mesh.origin = {412000.0, 2505000.0, 0.0};
  mesh.crs_wkt = runout::io::crs_wkt_from_epsg(32650);
  const int n = 200;
  const double step = 5.0;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = i * step, y = j * step;
      mesh.vertices.push_back({x, y, 100.0 + 0.05 * x + 5.0 * std::sin(x / 50.0) * std::cos(y / 70.0)});
      mesh.vertex_source.push_back(0);
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto id = [&](int a, int b) { return static_cast<std::uint32_t>(b * (n + 1) + a); };
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  runout::io::write_terrain_hdf5(work / "terrain.h5", mesh, "benchmark");

  // Thickness: 20 m over a 707 m square in the middle, on a 2 m grid.
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 400;
  grid.cell_width = grid.cell_height = 2.0;
  grid.origin_x = mesh.origin[0] + 100.0;
  grid.origin_y = mesh.origin[1] + 900.0;
  std::vector<float> thickness(grid.cell_count());
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      const double u = grid.centre_x(c) - mesh.origin[0] - 146.45, v = grid.centre_y(r) - mesh.origin[1] - 146.45;
      thickness[grid.index(c, r)] = (u >= 0 && u <= kSide && v >= 0 && v <= kSide) ? static_cast<float>(kThickness) : 0.0f;
    }
  runout::io::write_geotiff(work / "thickness.tif", grid, mesh.crs_wkt, {&thickness}, {"thickness_m"});

  const auto fill = [&](double dx, bool vtk, const std::string& name) {
    const fs::path output = work / name;
    fs::remove_all(output);
    std::ostringstream spacing;
    spacing.precision(10);
    spacing << dx;
    const runout::bench::ProcessRun run = runout::bench::run_process({RUNOUT_BINARY, "fill", "--terrain", (work / "terrain.h5").string(), "--thickness",
                                        (work / "thickness.tif").string(), "--dx-m", spacing.str(),
                                        "--materials", R"([{"id": 0, "model": "liang2017_dilatancy"}])", "--write-vtk",
                                        vtk ? "true" : "false", "-o", output.string()},
                                       work / (name + ".log"));
    if (run.exit_code != 0) {
      std::cerr << "runout_bench_fill: runout fill failed (see " << (work / (name + ".log")) << ")\n";
      std::exit(1);
    }
    const auto summary = nlohmann::json::parse(std::ifstream(output / "fill.json"));
    return std::make_pair(run, summary);
  };

  // Baseline: dx = 8 m, ~20,000 particles: the process with its libraries, nearly no particles.
  const auto [baseline, baseline_summary] = fill(8.0, false, "baseline");
  const double baseline_particles = baseline_summary["figures"]["particles"].get<double>();
  std::printf("baseline: %.0f particles, %.2f s, peak RSS %.0f MB\n\n", baseline_particles, baseline.wall_s,
              baseline.peak_rss_bytes / 1e6);
  std::printf("| target | particles | dx [m] | VTK | wall [s] | particles/s | peak RSS [MB] | bytes/particle beyond output and baseline | volume error [%%] | time vs 1e5 |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  nlohmann::json results = nlohmann::json::array();
  double first_time = 0.0;
  for (const double count : counts) {
    const double dx = std::cbrt(kSide * kSide * kThickness / count);
    for (const bool vtk : {false, true}) {
      std::ostringstream name;
      name << "fill_" << count << (vtk ? "_vtk" : "");
      const auto [run, summary] = fill(dx, vtk, name.str());
      const double particles = summary["figures"]["particles"].get<double>();
      const double extra = (run.peak_rss_bytes - baseline.peak_rss_bytes - kBytesPerParticle * particles) / particles;
      if (first_time == 0.0) first_time = run.wall_s;
      std::printf("| %.0e | %.0f | %.3f | %s | %.2f | %.3g | %.0f | %.0f | %.4f | %.1f |\n", count, particles, dx, vtk ? "yes" : "no",
                  run.wall_s, particles / run.wall_s, run.peak_rss_bytes / 1e6, extra,
                  summary["figures"]["volume_difference_percent"].get<double>(), run.wall_s / first_time);
      results.push_back({{"target", count}, {"particles", particles}, {"dx_m", dx}, {"vtk", vtk}, {"wall_s", run.wall_s},
                         {"peak_rss_bytes", run.peak_rss_bytes}, {"extra_bytes_per_particle", extra},
                         {"build_s", summary["seconds"]["build"]}});
    }
  }
  std::ofstream(work / "fill_benchmark.json")
      << nlohmann::json{{"baseline_peak_rss_bytes", baseline.peak_rss_bytes}, {"runs", results}}.dump(2) << "\n";
  std::printf("\nJSON: %s\n", (work / "fill_benchmark.json").c_str());
  return 0;
}
