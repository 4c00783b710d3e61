#pragma once
/// \file
/// Planar polygon and polyline geometry the terrain stage needs: point-in-polygon (even-odd,
/// so holes and multi-polygons need no special care), which raster cells a polygon covers,
/// and crossing tests between polylines.

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "runout/io/raster.hpp"

namespace runout::terrain {

using Ring = std::vector<std::array<double, 2>>;

/// A set of rings read with the even-odd rule: a point is inside when a ray from it crosses
/// the rings an odd number of times.
class PolygonSet {
 public:
  explicit PolygonSet(std::vector<Ring> rings);
  /// True if (x, y) is inside.
  bool contains(double x, double y) const;
  /// Sets `mask[cell] = value` for every cell of `grid` whose centre is inside.
  void rasterise(const io::GridGeometry& grid, std::vector<std::uint8_t>& mask, std::uint8_t value) const;
  /// Sum of signed areas with the even-odd rule (rings must not cross) [m^2].
  double area() const;
  const std::vector<Ring>& rings() const { return rings_; }
  bool empty() const { return rings_.empty(); }

 private:
  std::vector<Ring> rings_;  ///< open rings (last vertex != first)
};

/// Two polylines that cross or touch, with where.
struct PolylineCrossing {
  std::size_t first_line = 0;
  std::size_t second_line = 0;  ///< == first_line for a self-crossing
  std::array<double, 2> near{};  ///< a point close to the crossing
};

/// The first crossing (or touching) found among `lines` (each closed if its last point equals
/// its first), or nothing. Consecutive segments of one line may share their common vertex;
/// anything else counts. Uses exact orientation predicates; O(n log n) expected with a grid.
std::optional<PolylineCrossing> find_crossing(const std::vector<std::vector<std::array<double, 2>>>& lines);

}  // namespace runout::terrain
