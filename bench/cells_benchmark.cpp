// Neighbour search cost where the particles' bounding box is mostly empty (docs/benchmarks.md): a thin
// flow two particles deep down a long slope, and the same flow with a few particles flung far
// from it (the flying particles of a real path, which stretch the box). Times one cell-list
// build (binning and ordering) and one neighbour-list build, each the median of `repeats`, and
// the resident memory they leave, at dx 5 m and h = 1.3 dx (the scene's), OpenMP threads as the
// environment sets them.
//
//   runout_bench_cells [--particles 3000,30000] [--repeats 5]

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "runout/sph/cell_list.hpp"

namespace {

using runout::sph::Vec3;

/// A sheet two particles deep, `count` particles at dx 5 m, down a slope falling 1.7 km over
/// 3 km (the path), 40 m wide; `flung` of them moved 3 km ahead, 1 km aside and 1.7 km up.
std::vector<Vec3> thin_flow(std::size_t count, std::size_t flung) {
  constexpr double kDx = 5.0, kFall = 1700.0 / 3000.0;
  const std::size_t across = 8, along = std::max<std::size_t>(1, count / (2 * across));
  std::vector<Vec3> points;
  for (std::size_t a = 0; a < along && points.size() < count; ++a)
    for (std::size_t b = 0; b < across; ++b)
      for (int c = 0; c < 2; ++c) {
        const double x = a * kDx;
        points.push_back({x, b * kDx, -kFall * x + (c + 0.5) * kDx});
      }
  points.resize(std::min(points.size(), count));
  for (std::size_t f = 0; f < flung && f < points.size(); ++f) {
    points[f][0] += 3000.0;
    points[f][1] += 1000.0;
    points[f][2] += 1700.0;
  }
  return points;
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

double resident_mb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

std::vector<std::size_t> sizes_from(const std::string& text) {
  std::vector<std::size_t> sizes;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) sizes.push_back(std::stoul(item));
  return sizes;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::size_t> sizes{3000, 30000};
  int repeats = 5;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    if (flag == "--particles") sizes = sizes_from(argv[a + 1]);
    else if (flag == "--repeats") repeats = std::max(1, std::atoi(argv[a + 1]));
    else {
      std::fprintf(stderr, "runout_bench_cells: unknown option %s\n", flag.c_str());
      return 2;
    }
  }
  constexpr double kRadius = 2.0 * 1.3 * 5.0 * 1.05;  // 2h with a 5% skin [m]
  std::printf("| particles | flung | cell-list build [ms] | neighbour lists [ms] | neighbours/particle | peak RSS [MB] |\n|---|---|---|---|---|---|\n");
  for (const std::size_t count : sizes)
    for (const std::size_t flung : {std::size_t{0}, std::size_t{10}}) {
      const std::vector<Vec3> points = thin_flow(count, flung);
      runout::sph::CellList cells;
      runout::sph::NeighbourLists lists;
      std::vector<double> build_ms, list_ms;
      for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        cells.build(points, kRadius);
        const auto t1 = std::chrono::steady_clock::now();
        cells.neighbour_lists(points, kRadius, lists);
        const auto t2 = std::chrono::steady_clock::now();
        build_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        list_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
      }
      std::printf("| %zu | %zu | %.3g | %.3g | %.1f | %.0f |\n", points.size(), flung, median(build_ms), median(list_ms),
                  static_cast<double>(lists.total()) / static_cast<double>(points.size()), resident_mb());
    }
  return 0;
}
