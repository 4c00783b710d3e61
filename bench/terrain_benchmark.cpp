// Terrain-stage benchmark: a 2000 x 2000-cell synthetic DEM to a TIN at several tolerances,
// each as a separate `runout terrain` process so wall time and peak memory (wait4's
// ru_maxrss) cover the whole stage, file reading and writing included. Baseline, measured in
// the same run: a Delaunay triangulation of every cell centre (no simplification), the TIN a
// scene would carry if it modelled all the DEM's cells.
//
//   runout_bench_terrain [--size 2000] [--tolerances 0.1,0.5,2] [--work DIR]

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_traits_xy_3.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/raster.hpp"

namespace {

namespace fs = std::filesystem;

/// Deterministic value noise in [-1, 1] on a unit lattice with smoothstep blending.
double lattice_value(long long i, long long j, std::uint64_t seed) {
  std::uint64_t h = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ULL ^ static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4FULL ^ seed;
  h ^= h >> 33;
  h *= 0xFF51AFD7ED558CCDULL;
  h ^= h >> 33;
  return static_cast<double>(h >> 11) / static_cast<double>(1ULL << 53) * 2.0 - 1.0;
}

double value_noise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const long long i = static_cast<long long>(fx), j = static_cast<long long>(fy);
  const double u = x - fx, v = y - fy;
  const double su = u * u * (3 - 2 * u), sv = v * v * (3 - 2 * v);
  const double a = lattice_value(i, j, seed), b = lattice_value(i + 1, j, seed);
  const double c = lattice_value(i, j + 1, seed), d = lattice_value(i + 1, j + 1, seed);
  return (a + su * (b - a)) * (1 - sv) + (c + su * (d - c)) * sv;
}

/// Hilly terrain [m]: a valley trend plus six octaves of noise from 800 m (40 m amplitude)
/// down to 25 m (1.25 m amplitude), like a 2 m lidar DEM of rough hill country.
double synthetic_height(double x, double y) {
  double z = 300.0 + 0.08 * y + 30.0 * std::cos(x / 900.0);
  double wavelength = 800.0, amplitude = 40.0;
  for (int octave = 0; octave < 6; ++octave) {
    z += amplitude * value_noise(x / wavelength, y / wavelength, 1234567 + octave);
    wavelength /= 2.0;
    amplitude /= 2.0;
  }
  return z;
}

double full_resolution_baseline(const runout::io::Raster& dem, std::size_t& triangles) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Traits = CGAL::Projection_traits_xy_3<Kernel>;
  using Delaunay = CGAL::Delaunay_triangulation_2<Traits>;
  std::vector<Traits::Point_2> points;
  points.reserve(dem.grid.cell_count());
  for (int r = 0; r < dem.grid.rows; ++r)
    for (int c = 0; c < dem.grid.columns; ++c)
      points.emplace_back(dem.grid.centre_x(c) - dem.grid.origin_x, dem.grid.centre_y(r) - dem.grid.origin_y + dem.grid.rows * dem.grid.cell_height, dem.at(c, r));
  const auto start = std::chrono::steady_clock::now();
  Delaunay triangulation(points.begin(), points.end());  // spatially sorted batch insertion
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  triangles = triangulation.number_of_faces();
  return seconds;
}

}  // namespace

int main(int argc, char** argv) {
  int size = 2000;
  std::vector<double> tolerances = {0.1, 0.5, 2.0};
  fs::path work = fs::temp_directory_path() / "runout_bench_terrain";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--size") size = std::stoi(argv[i + 1]);
    else if (flag == "--work") work = argv[i + 1];
    else if (flag == "--tolerances") {
      tolerances.clear();
      std::stringstream list(argv[i + 1]);
      for (std::string item; std::getline(list, item, ',');) tolerances.push_back(std::stod(item));
    } else {
      std::cerr << "runout_bench_terrain: unknown flag " << flag << "\n";
      return 2;
    }
  }
  fs::create_directories(work);

  runout::io::Raster dem;
  dem.grid.columns = dem.grid.rows = size;
  dem.grid.cell_width = dem.grid.cell_height = 2.0;
  dem.grid.origin_x = 412000.0;
  dem.grid.origin_y = 2505000.0 + size * 2.0;
  dem.crs_wkt = runout::io::crs_wkt_from_epsg(32650);
  dem.values.resize(dem.grid.cell_count());
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c)
      dem.values[dem.grid.index(c, r)] = static_cast<float>(synthetic_height(dem.grid.centre_x(c) - 412000.0, dem.grid.centre_y(r) - 2505000.0));
  const fs::path dem_path = work / "synthetic_dem.tif";
  runout::io::write_geotiff(dem_path, dem.grid, dem.crs_wkt, {&dem.values}, {"elevation_m"});

  std::size_t full_triangles = 0;
  const double full_seconds = full_resolution_baseline(dem, full_triangles);
  const double cells = static_cast<double>(dem.grid.cell_count());

  nlohmann::json results = nlohmann::json::array();
  std::printf("| tolerance [m] | triangles | share of full TIN | max error [m] | RMS error [m] | wall [s] | peak RSS [MB] | cells/s | time vs full Delaunay |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| full (baseline) | %zu | 1 | 0 | 0 | %.2f (triangulation only) | - | %.3g | 1 |\n", full_triangles, full_seconds,
              cells / full_seconds);
  for (const double tolerance : tolerances) {
    std::ostringstream name;
    name << "tin_" << tolerance;
    const fs::path output = work / name.str();
    fs::remove_all(output);
    const runout::bench::ProcessRun run = runout::bench::run_process({RUNOUT_BINARY, "terrain", "--dem", dem_path.string(), "--tolerance-m",
                                        std::to_string(tolerance), "--write-raster", "false", "-o", output.string()},
                                       work / (name.str() + ".log"));
    if (run.exit_code != 0) {
      std::cerr << "runout_bench_terrain: runout terrain failed for tolerance " << tolerance << " (see " << (work / (name.str() + ".log")) << ")\n";
      return 1;
    }
    const auto summary = nlohmann::json::parse(std::ifstream(output / "terrain.json"));
    const auto& figures = summary["figures"];
    const double triangles = figures["triangles"].get<double>();
    std::printf("| %.2g | %.0f | %.4f | %.3f | %.3f | %.2f | %.0f | %.3g | %.2f |\n", tolerance, triangles,
                triangles / static_cast<double>(full_triangles), figures["error"]["max_m"].get<double>(),
                figures["error"]["rms_m"].get<double>(), run.wall_s, run.peak_rss_bytes / 1e6, cells / run.wall_s,
                run.wall_s / full_seconds);
    results.push_back({{"tolerance_m", tolerance}, {"triangles", triangles}, {"max_error_m", figures["error"]["max_m"]},
                       {"rms_error_m", figures["error"]["rms_m"]}, {"wall_s", run.wall_s}, {"peak_rss_mb", run.peak_rss_bytes / 1e6},
                       {"build_s", summary["seconds"]["build"]}});
  }
  const nlohmann::json report = {{"dem_cells", cells}, {"full_delaunay_s", full_seconds}, {"full_triangles", full_triangles}, {"runs", results}};
  std::ofstream(work / "terrain_benchmark.json") << report.dump(2) << "\n";
  std::printf("\nJSON: %s\n", (work / "terrain_benchmark.json").c_str());
  return 0;
}
