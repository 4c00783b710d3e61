// Postprocessing throughput (the goal: 1e6 particles into a 2000 x 2000 raster with
// outline and metrics in at most 10 s): a deposit of N particles scattered over a lobe
// 10 km x 10 km wide (cells of 5 m: a 2000 x 2000 raster), timed in three parts: the thickness
// raster (area-weighted footprints), the runout metrics, and the outline polygonised by GDAL
// into memory. No files are written (the GeoTIFF write is GDAL's, not ours).
//
//   runout_bench_post [--particles 1000000]

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "runout/io/raster.hpp"
#include "runout/post/deposit.hpp"
#include "runout/post/figure.hpp"
#include "runout/io/polygons.hpp"

int main(int argc, char** argv) {
  std::size_t count = 1000000;
  for (int i = 1; i + 1 < argc; i += 2)
    if (std::string(argv[i]) == "--particles") count = std::stoul(argv[i + 1]);
  runout::io::initialise_gdal();
  std::mt19937_64 random(1);
  std::normal_distribution<double> spread(0.0, 1.0);
  std::vector<runout::post::Point3> start(count), end(count);
  std::vector<double> volume(count, 125.0), mass(count, 125.0 * 1940.0);
  for (std::size_t n = 0; n < count; ++n) {
    // A lobe: a disc of 5 km radius, thickest in the middle.
    double x, y;
    do {
      x = 1700.0 * spread(random);
      y = 1700.0 * spread(random);
    } while (x * x + y * y > 4.9e3 * 4.9e3);
    end[n] = {500000.0 + 5000.0 + x, 4000000.0 + 5000.0 + y, 100.0};
    start[n] = {end[n][0] - 800.0, end[n][1] - 300.0, 250.0 + 0.01 * spread(random)};
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto grid = runout::post::grid_around(end, 5.0, 5.0);
  const auto thickness = runout::post::deposit_thickness(end, volume, 5.0, grid);
  const auto t1 = Clock::now();
  const auto metrics = runout::post::runout_metrics(start, end, mass);
  const auto t2 = Clock::now();
  const std::size_t polygons = runout::io::write_threshold_outline("", "Memory", grid, "EPSG:32633", thickness, 0.5);
  const auto t3 = Clock::now();
  // The PNG map over the same raster, on a plane terrain of two triangles (its hillshade grid
  // is the map's: about 900 cells wide).
  runout::post::DepositMap map;
  map.title = "benchmark";
  map.crs_name = "WGS 84 / UTM zone 33N";
  map.thickness_grid = grid;
  map.thickness = thickness;
  map.terrain_grid = grid;
  map.terrain_grid.cell_width = map.terrain_grid.cell_height = grid.columns * grid.cell_width / 900.0;
  map.terrain_grid.columns = 900;
  map.terrain_grid.rows = static_cast<int>(grid.rows * grid.cell_height / map.terrain_grid.cell_height);
  map.elevation.resize(map.terrain_grid.cell_count());
  for (int r = 0; r < map.terrain_grid.rows; ++r)
    for (int c = 0; c < map.terrain_grid.columns; ++c) map.elevation[map.terrain_grid.index(c, r)] = 0.01 * map.terrain_grid.centre_y(r);
  runout::post::write_deposit_map_png("post_benchmark_map.png", map);
  const auto t4 = Clock::now();
  const auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  std::printf("| particles | raster | thickness raster [s] | metrics [s] | outline [s] | total [s] | PNG map [s] | polygons | L_M [m] |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| %zu | %d x %d | %.3f | %.3f | %.3f | %.3f | %.3f | %zu | %.1f |\n", count, grid.columns, grid.rows, seconds(t0, t1),
              seconds(t1, t2), seconds(t2, t3), seconds(t0, t3), seconds(t3, t4), polygons, metrics.largest_displacement);
  return 0;
}
