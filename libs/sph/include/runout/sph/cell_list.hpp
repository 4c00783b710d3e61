#pragma once
/// \file
/// Cell-linked-list neighbour search: points are binned into cubic cells of half the interaction
/// radius, which also gives the order that puts particles of one cell next to each other in
/// memory. A compact box keeps every cell (a counting sort, O(N + cells)); a box mostly empty
/// (more than 32 cells a particle) keeps only its occupied cells (a stable radix sort of their
/// keys, in the same order, and a table of their x-rows), so that a build costs and holds what
/// the particles need, not the volume of their bounding box: a flow spread down a 3 km path with
/// 1.7 km of relief filled a dense grid of 2.8e7 cells for 3,000 particles (docs/benchmarks.md).
/// Neighbour lists are then built from the cells within reach (up to 5 x 5 x 5, those farther
/// than the radius skipped; each x-row of them found by its key, or through the row table once
/// per cell), in parallel and deterministically, in one pass.
///
/// Why half-radius cells: with cells of one radius a particle checks 27 cells, 27 / (4 pi / 3)
/// = 6.4 candidates per neighbour; with half-radius cells and the far cells skipped about 2.7.

#include <array>
#include <cstdint>
#include <limits>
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
  /// Bins `positions` for searches within `radius` [m] (cells of radius / 2); only occupied
  /// cells are stored. \throws std::invalid_argument for a non-positive radius or a bounding
  /// box beyond 2^62 cells.
  void build(const std::vector<Vec3>& positions, double radius);

  /// Particle indices sorted by cell (row-major cell order): applying this permutation to
  /// the particle arrays makes the neighbours of a particle close in memory.
  const std::vector<std::uint32_t>& cell_order() const { return order_; }

  /// Lists, for every particle of `positions` (those given to build), the others within
  /// `radius` (<= build's) [m]. With `passive` (one flag per particle, e.g. wall particles), a
  /// passive particle lists only the active ones, found from the active particles' lists
  /// without a search of its own: a terrain carried by 1e5 wall particles then costs what
  /// the soil near it costs. The lists do not depend on the thread count or schedule.
  /// \throws std::invalid_argument for a radius beyond build's or a wrong number of flags.
  void neighbour_lists(const std::vector<Vec3>& positions, double radius, NeighbourLists& lists,
                       const std::vector<std::uint8_t>* passive = nullptr);

 private:
  /// Gives each passive particle of `lists` (which list none yet) the active ones that list it.
  static void add_passive_lists(NeighbourLists& lists, const std::vector<std::uint8_t>& passive);
  long long cell_of(double coordinate, int axis) const;
  std::uint64_t linear(long long i, long long j, long long k) const {
    return static_cast<std::uint64_t>((k * dims_[1] + j) * dims_[0] + i);
  }
  /// The slots of order_ holding the particles of the occupied cells with keys in [first, last]
  /// (one x-row of cells), and the occupied cells' range [cell_begin, cell_end).
  struct RowRun {
    std::uint32_t begin = 0, end = 0, cell_begin = 0, cell_end = 0;
  };
  /// \param hint where to start looking: an occupied cell's index near the answer.
  RowRun row_run(std::uint64_t first, std::uint64_t last, std::uint32_t hint) const;
  /// Sparse: the x-rows of occupied cells within reach of one cell (kReach cells and one more
  /// each side along x), found once per cell and kept for the particles of that cell that follow
  /// (in the solver's cell order, all of them).
  static constexpr long long kReach = 2, kRows = 2 * kReach + 1;
  struct RowCache {
    std::uint32_t cell = std::numeric_limits<std::uint32_t>::max();
    std::array<RowRun, kRows * kRows> runs;
  };
  /// Fills `cache` for the cell (ci, cj, ck), whose index into cell_start_ is `cell`.
  void fill_row_cache(RowCache& cache, std::uint32_t cell, long long ci, long long cj, long long ck) const;
  /// The run of row (j, k) from x-cell i0 to i1, for a particle of the cell (cj, ck) that
  /// `cache` holds (sparse) or directly by key (dense).
  RowRun particle_row(const RowCache& cache, long long i0, long long i1, long long j, long long k, long long cj, long long ck) const;

  double radius_ = 1.0;     ///< the largest radius a search may use [m]
  double cell_size_ = 0.5;  ///< radius_ / 2 [m]
  Vec3 lower_{};
  std::array<long long, 3> dims_{1, 1, 1};
  /// The x-row (j, k) a key lies in, and a hash of it for the row table.
  std::uint64_t row_of(std::uint64_t key) const { return key / static_cast<std::uint64_t>(dims_[0]); }
  static std::uint64_t row_hash(std::uint64_t row) { return (row * 0x9E3779B97F4A7C15ULL) >> 20; }

  bool dense_ = true;  ///< every cell of the box kept (a cell's index is its key), else the occupied ones
  std::vector<std::uint64_t> cell_key_;    ///< sparse: the occupied cells' row-major keys, increasing
  std::vector<std::uint32_t> cell_start_;  ///< CSR over the cells (dense) or the occupied cells into order_
  std::vector<std::uint32_t> order_;
  std::vector<std::uint32_t> particle_cell_;  ///< each particle's cell (index into cell_start_)
  /// Sparse: an open-addressing table of the x-rows holding occupied cells (end 0: empty slot).
  struct RowSlot {
    std::uint64_t row = 0;
    std::uint32_t begin = 0, end = 0;
  };
  std::vector<RowSlot> row_table_;
  std::size_t row_mask_ = 0;
  std::vector<std::uint64_t> key_;            ///< each particle's cell key (build's scratch)
  std::vector<std::uint32_t> sort_scratch_;   ///< the radix sort's second buffer
  /// Rows of each block of particles of one group, filled by one thread each and then
  /// appended to the lists in block order (kept between calls to reuse their memory).
  std::vector<std::vector<std::uint32_t>> block_rows_;
};

}  // namespace runout::sph
