#include "runout/terrain/polygon.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "runout/core/error.hpp"
#include "runout/io/vector.hpp"

namespace runout::terrain {

PolygonSet::PolygonSet(std::vector<Ring> rings) {
  for (auto& ring : rings) {
    if (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();
    if (ring.size() >= 3) rings_.push_back(std::move(ring));
  }
}

bool PolygonSet::contains(double x, double y) const {
  bool inside = false;
  for (const auto& ring : rings_) {
    for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
      const auto& a = ring[i];
      const auto& b = ring[j];
      if ((a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1])) inside = !inside;
    }
  }
  return inside;
}

void PolygonSet::rasterise(const io::GridGeometry& grid, std::vector<std::uint8_t>& mask, std::uint8_t value) const {
  std::vector<double> crossings;
  for (int row = 0; row < grid.rows; ++row) {
    const double y = grid.centre_y(row);
    crossings.clear();
    for (const auto& ring : rings_) {
      for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
        const auto& a = ring[i];
        const auto& b = ring[j];
        if ((a[1] > y) != (b[1] > y)) crossings.push_back(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
      }
    }
    std::sort(crossings.begin(), crossings.end());
    for (std::size_t k = 0; k + 1 < crossings.size(); k += 2) {
      // Cells whose centre x lies in [left, right): the same half-open rule as contains().
      const int first = std::max(0, static_cast<int>(std::ceil((crossings[k] - grid.origin_x) / grid.cell_width - 0.5)));
      const int last = std::min(grid.columns - 1,
                                static_cast<int>(std::ceil((crossings[k + 1] - grid.origin_x) / grid.cell_width - 0.5)) - 1);
      for (int column = first; column <= last; ++column) mask[grid.index(column, row)] = value;
    }
  }
}

namespace {
double ring_area(const Ring& ring) {
  double twice = 0.0;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
    twice += ring[j][0] * ring[i][1] - ring[i][0] * ring[j][1];
  return std::abs(twice) / 2.0;
}
}  // namespace

double PolygonSet::area() const {
  // Even-odd: a ring nested inside an odd number of other rings is a hole.
  double total = 0.0;
  for (std::size_t r = 0; r < rings_.size(); ++r) {
    int depth = 0;
    for (std::size_t other = 0; other < rings_.size(); ++other)
      if (other != r && PolygonSet({rings_[other]}).contains(rings_[r][0][0], rings_[r][0][1])) ++depth;
    total += (depth % 2 == 0 ? 1.0 : -1.0) * ring_area(rings_[r]);
  }
  return total;
}

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point2 = Kernel::Point_2;
using Segment2 = Kernel::Segment_2;

struct SegmentRef {
  std::size_t line;
  std::size_t index;  ///< segment index within its line
};

}  // namespace

std::optional<PolylineCrossing> find_crossing(const std::vector<std::vector<std::array<double, 2>>>& lines) {
  // Uniform grid over the bounding box, cell size ~ the mean segment length.
  double min_x = INFINITY, min_y = INFINITY, max_x = -INFINITY, max_y = -INFINITY, length = 0.0;
  std::size_t segment_count = 0;
  for (const auto& line : lines) {
    for (std::size_t i = 0; i < line.size(); ++i) {
      min_x = std::min(min_x, line[i][0]);
      max_x = std::max(max_x, line[i][0]);
      min_y = std::min(min_y, line[i][1]);
      max_y = std::max(max_y, line[i][1]);
      if (i > 0) {
        length += std::hypot(line[i][0] - line[i - 1][0], line[i][1] - line[i - 1][1]);
        ++segment_count;
      }
    }
  }
  if (segment_count == 0) return std::nullopt;
  const double extent = std::max(max_x - min_x, max_y - min_y);
  double cell = std::max(length / static_cast<double>(segment_count), extent / 4096.0);
  if (!(cell > 0)) cell = 1.0;
  const auto key = [&](long long i, long long j) { return (i << 32) ^ (j & 0xffffffffLL); };
  std::unordered_map<long long, std::vector<SegmentRef>> buckets;
  const auto segment_of = [&](const SegmentRef& ref) {
    const auto& line = lines[ref.line];
    return Segment2(Point2(line[ref.index][0], line[ref.index][1]), Point2(line[ref.index + 1][0], line[ref.index + 1][1]));
  };
  const auto adjacent = [&](const SegmentRef& a, const SegmentRef& b) {
    if (a.line != b.line) return false;
    const std::size_t count = lines[a.line].size() - 1;
    const bool closed = lines[a.line].front() == lines[a.line].back();
    const std::size_t lo = std::min(a.index, b.index), hi = std::max(a.index, b.index);
    return hi - lo == 1 || (closed && lo == 0 && hi == count - 1);
  };
  for (std::size_t l = 0; l < lines.size(); ++l) {
    const auto& line = lines[l];
    for (std::size_t s = 0; s + 1 < line.size(); ++s) {
      const SegmentRef ref{l, s};
      const Segment2 segment = segment_of(ref);
      const long long i0 = static_cast<long long>(std::floor((std::min(line[s][0], line[s + 1][0]) - min_x) / cell));
      const long long i1 = static_cast<long long>(std::floor((std::max(line[s][0], line[s + 1][0]) - min_x) / cell));
      const long long j0 = static_cast<long long>(std::floor((std::min(line[s][1], line[s + 1][1]) - min_y) / cell));
      const long long j1 = static_cast<long long>(std::floor((std::max(line[s][1], line[s + 1][1]) - min_y) / cell));
      for (long long i = i0; i <= i1; ++i) {
        for (long long j = j0; j <= j1; ++j) {
          auto& bucket = buckets[key(i, j)];
          for (const auto& other : bucket) {
            const Segment2 other_segment = segment_of(other);
            if (adjacent(ref, other)) {
              // Neighbours share one vertex; they cross only if they fold back onto each other.
              const bool folds_back =
                  CGAL::collinear(segment.source(), segment.target(), other_segment.source()) &&
                  CGAL::collinear(segment.source(), segment.target(), other_segment.target()) &&
                  segment.to_vector() * other_segment.to_vector() < 0;
              if (!folds_back) continue;
            } else if (!CGAL::do_intersect(segment, other_segment)) {
              continue;
            }
            return PolylineCrossing{other.line, l, {0.5 * (line[s][0] + line[s + 1][0]), 0.5 * (line[s][1] + line[s + 1][1])}};
          }
          bucket.push_back(ref);
        }
      }
    }
  }
  return std::nullopt;
}

}  // namespace runout::terrain
