#pragma once
/// \file
/// Cell-linked-list neighbour search: points are binned into cubic cells no smaller than the
/// interaction radius by a counting sort (O(N + cells)), which also gives the order that puts
/// particles of one cell next to each other in memory; neighbour lists are then built from
/// the 27 surrounding cells, in parallel and deterministically.

#include <array>
#include <cstdint>
#include <vector>

namespace runout::sph {

using Vec3 = std::array<double, 3>;

/// Compressed neighbour lists: the neighbours of particle i are
/// `neighbours[start[i]] .. neighbours[start[i + 1] - 1]`, in increasing index order,
/// excluding i itself.
struct NeighbourLists {
  std::vector<std::uint32_t> start;
  std::vector<std::uint32_t> neighbours;
  std::size_t total() const { return neighbours.size(); }
};

class CellList {
 public:
  /// Bins `positions` into cells of side `cell_size` [m] over their bounding box.
  /// \throws std::invalid_argument for a non-positive cell size or a grid beyond 2^31 cells.
  void build(const std::vector<Vec3>& positions, double cell_size);

  /// Particle indices sorted by cell (row-major cell order): applying this permutation to
  /// the particle arrays makes the neighbours of a particle close in memory.
  const std::vector<std::uint32_t>& cell_order() const { return order_; }

  /// Lists, for every particle, the others within `radius` (<= the cell size) [m]. With
  /// `passive` (one flag per particle, e.g. wall particles), a passive particle lists only the
  /// active ones, and one with no active particle in its 27 cells lists nothing without
  /// looking: a terrain carried by 1e5 wall particles then costs what the soil near it costs.
  void neighbour_lists(const std::vector<Vec3>& positions, double radius, NeighbourLists& lists,
                       const std::vector<std::uint8_t>* passive = nullptr) const;

 private:
  std::array<long long, 3> cell_of(const Vec3& position) const;
  long long linear(long long i, long long j, long long k) const { return (k * dims_[1] + j) * dims_[0] + i; }

  double cell_size_ = 1.0;
  Vec3 lower_{};
  std::array<long long, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_;  ///< CSR over cells into order_
  std::vector<std::uint32_t> order_;
};

}  // namespace runout::sph
