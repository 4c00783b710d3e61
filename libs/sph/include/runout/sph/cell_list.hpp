#pragma once
/// \file
/// Cell-linked-list neighbour search: points are binned by a counting sort (O(N + cells)) into
/// cubic cells of half the interaction radius, which also gives the order that puts particles
/// of one cell next to each other in memory; neighbour lists are then built from the cells
/// within reach (up to 5 x 5 x 5, those farther than the radius skipped), in parallel and
/// deterministically, in one pass.
///
/// Why half-radius cells: with cells of one radius a particle checks 27 cells, 27 / (4 pi / 3)
/// = 6.4 candidates per neighbour; with half-radius cells and the far cells skipped about 2.7.

#include <cstdint>
#include <vector>

#include "runout/sph/vec3.hpp"

namespace runout::sph {

/// Compressed neighbour lists: the neighbours of particle i are
/// `neighbours[start[i]] .. neighbours[start[i + 1] - 1]`, in increasing index order,
/// excluding i itself.
struct NeighbourLists {
  std::vector<std::uint32_t> start;
  std::vector<std::uint32_t> neighbours;
  std::size_t total() const { return neighbours.size(); }
};

/// Whether lists built at `at_build` within 2h + `skin` [m] still hold every pair now within 2h
/// at `positions`. A moving particle and a fixed one (`fixed`: wall particles) have closed by at
/// most |d_i|, d the displacement since the build; two moving ones by |d_i - d_j| <= |d_i - u| +
/// |d_j - u| for any u. So the lists stay complete while every |d_i| < skin and every |d_i - u|
/// < skin / 2, u the midpoint of the displacements' range: a flow moving together (a
/// landslide's front and tail, displaced one way) then rebuilds less often than on the usual
/// max |d_i| < skin / 2 (a third less on the 5 m Shenzhen run, docs/sph.md).
bool lists_still_complete(const std::vector<Vec3>& positions, const std::vector<Vec3>& at_build, const std::vector<std::uint8_t>& fixed,
                          double skin);

class CellList {
 public:
  /// Bins `positions` for searches within `radius` [m] (cells of radius / 2) over their
  /// bounding box. \throws std::invalid_argument for a non-positive radius or a grid beyond
  /// 2^31 cells.
  void build(const std::vector<Vec3>& positions, double radius);

  /// Particle indices sorted by cell (row-major cell order): applying this permutation to
  /// the particle arrays makes the neighbours of a particle close in memory.
  const std::vector<std::uint32_t>& cell_order() const { return order_; }

  /// Lists, for every particle of `positions` (those given to build), the others within
  /// `radius` (<= build's) [m]. With `passive` (one flag per particle, e.g. wall particles), a
  /// passive particle lists only the active ones, and one with no active particle in reach
  /// lists nothing without looking: a terrain carried by 1e5 wall particles then costs what
  /// the soil near it costs. The lists do not depend on the thread count or schedule.
  /// \throws std::invalid_argument for a radius beyond build's or a wrong number of flags.
  void neighbour_lists(const std::vector<Vec3>& positions, double radius, NeighbourLists& lists,
                       const std::vector<std::uint8_t>* passive = nullptr);

 private:
  long long cell_of(double coordinate, int axis) const;
  long long linear(long long i, long long j, long long k) const { return (k * dims_[1] + j) * dims_[0] + i; }

  double radius_ = 1.0;     ///< the largest radius a search may use [m]
  double cell_size_ = 0.5;  ///< radius_ / 2 [m]
  Vec3 lower_{};
  std::array<long long, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_;  ///< CSR over cells into order_
  std::vector<std::uint32_t> order_;
  /// Rows of each block of particles of one group, filled by one thread each and then
  /// appended to the lists in block order (kept between calls to reuse their memory).
  std::vector<std::vector<std::uint32_t>> block_rows_;
};

}  // namespace runout::sph
