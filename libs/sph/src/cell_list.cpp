#include "runout/sph/cell_list.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace runout::sph {

namespace {

/// Cells per interaction radius along each axis.
constexpr int kCellsPerRadius = 2;

/// Particles per block of the one-pass list build: each block's rows are written by one thread
/// into the block's own buffer, so the join in block order does not depend on the schedule.
constexpr std::size_t kBlock = 512;

/// Blocks built in parallel before their rows are appended to the lists (16k particles).
constexpr std::size_t kBlocksPerGroup = 32;

/// Up to this many cells a particle (and at least kDenseCellsAtLeast), every cell of the
/// bounding box is kept, found by its key without a search; beyond it (a box mostly empty: a
/// flow spread down a long path, a few particles flung far from it) only the occupied ones. A
/// dense cell costs 5 B and two passes; a search over occupied cells costs more than the dense
/// grid's clearing until about a hundred cells a particle (bench/cells_benchmark.cpp).
constexpr double kDenseCellsPerParticle = 32.0, kDenseCellsAtLeast = 65536.0;

/// Distance [m] from `x` to the interval [low, low + width] along one axis (0 inside).
double gap(double x, double low, double width) {
  if (x < low) return low - x;
  if (x > low + width) return x - low - width;
  return 0.0;
}

/// Appends block b's rows (its particles' counts already in lists.start[i + 1]) to the lists.
void append_block(NeighbourLists& lists, const std::vector<std::uint32_t>& rows, std::size_t b, std::size_t count) {
  std::size_t used = 0;
  const std::size_t done = std::min(count, (b + 1) * kBlock);
  for (std::size_t i = b * kBlock; i < done; ++i) used += lists.start[i + 1];
  // Beyond the capacity (the first build, or lists that grew): reserve what the rows so far
  // project for all particles, plus 5%, and at least a quarter more -- not double, so that
  // the capacity stays near the lists' size and the first build copies little.
  const std::size_t needed = lists.neighbours.size() + used;
  if (needed > lists.neighbours.capacity()) {
    const std::size_t projected = static_cast<std::size_t>(static_cast<double>(needed) * static_cast<double>(count) / static_cast<double>(done) * 1.05);
    lists.neighbours.reserve(std::max({needed, projected, lists.neighbours.capacity() + lists.neighbours.capacity() / 4}));
  }
  lists.neighbours.insert(lists.neighbours.end(), rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(used));
}

}  // namespace

bool lists_still_complete(const std::vector<Vec3>& positions, const std::vector<Vec3>& at_build, const std::vector<std::uint8_t>& fixed,
                          double skin) {
  if (at_build.size() != positions.size() || fixed.size() != positions.size()) return false;
  const auto displacement = [&](std::size_t i) {
    return Vec3{positions[i][0] - at_build[i][0], positions[i][1] - at_build[i][1], positions[i][2] - at_build[i][2]};
  };
  Vec3 low{}, high{};
  for (int a = 0; a < 3; ++a) {
    low[a] = std::numeric_limits<double>::infinity();
    high[a] = -low[a];
  }
  double largest = 0.0;  // max |d|^2 [m^2]
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (fixed[i]) continue;
    const Vec3 d = displacement(i);
    largest = std::max(largest, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int a = 0; a < 3; ++a) {
      low[a] = std::min(low[a], d[a]);
      high[a] = std::max(high[a], d[a]);
    }
  }
  if (!(largest < skin * skin)) return false;  // also catches NaN
  const Vec3 middle = {0.5 * (low[0] + high[0]), 0.5 * (low[1] + high[1]), 0.5 * (low[2] + high[2])};
  double spread = 0.0;  // max |d - u|^2 [m^2]
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (fixed[i]) continue;
    const Vec3 d = displacement(i);
    const Vec3 off = {d[0] - middle[0], d[1] - middle[1], d[2] - middle[2]};
    spread = std::max(spread, off[0] * off[0] + off[1] * off[1] + off[2] * off[2]);
  }
  return spread < 0.25 * skin * skin;
}

long long CellList::cell_of(double coordinate, int axis) const {
  return std::clamp(static_cast<long long>(std::floor((coordinate - lower_[axis]) / cell_size_)), 0LL, dims_[axis] - 1);
}

void CellList::build(const std::vector<Vec3>& positions, double radius) {
  if (!(radius > 0)) throw std::invalid_argument("cell list: the search radius must be positive");
  if (positions.size() >= std::numeric_limits<std::uint32_t>::max()) throw std::invalid_argument("cell list: more than 2^32 particles");
  radius_ = radius;
  cell_size_ = radius / kCellsPerRadius;
  Vec3 upper{};
  for (int d = 0; d < 3; ++d) {
    lower_[d] = std::numeric_limits<double>::infinity();
    upper[d] = -lower_[d];
  }
  for (const auto& p : positions)
    for (int d = 0; d < 3; ++d) {
      lower_[d] = std::min(lower_[d], p[d]);
      upper[d] = std::max(upper[d], p[d]);
    }
  if (positions.empty()) lower_ = upper = {0, 0, 0};
  double cells = 1.0;
  for (int d = 0; d < 3; ++d) {
    const double along = std::floor((upper[d] - lower_[d]) / cell_size_) + 1.0;
    cells *= along;
    if (!(cells < 0x1p62)) throw std::invalid_argument("cell list: more than 2^62 cells; the particles are too spread out");
    dims_[d] = static_cast<long long>(along);
  }
  const std::size_t count = positions.size();
  key_.resize(count);
  std::uint64_t largest_key = 0;
  for (std::size_t p = 0; p < count; ++p) {
    const auto& x = positions[p];
    key_[p] = linear(cell_of(x[0], 0), cell_of(x[1], 1), cell_of(x[2], 2));
    largest_key = std::max(largest_key, key_[p]);
  }
  particle_cell_.resize(count);
  order_.resize(count);
  cell_key_.clear();
  // (A dense cell's index is its key, held in 32 bits.)
  dense_ = cells <= kDenseCellsPerParticle * static_cast<double>(count) + kDenseCellsAtLeast && cells < 0x1p32;
  if (dense_) {
    // Every cell of the box: a counting sort by key, O(N + cells), and a cell's index is its key.
    cell_start_.assign(static_cast<std::size_t>(cells) + 1, 0);
    for (std::size_t p = 0; p < count; ++p) ++cell_start_[key_[p] + 1];
    for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
    sort_scratch_.assign(cell_start_.begin(), cell_start_.end() - 1);  // each cell's next free slot
    for (std::size_t p = 0; p < count; ++p) {
      order_[sort_scratch_[key_[p]]++] = static_cast<std::uint32_t>(p);
      particle_cell_[p] = static_cast<std::uint32_t>(key_[p]);
    }
    return;
  }
  // The occupied cells alone: a stable LSD radix sort of the particle indices by key, 11 bits a
  // pass, as many passes as the largest key needs (particles of one cell keep their index order,
  // as the counting sort gives them: the same order, so the same results bit for bit).
  constexpr int kDigitBits = 11;
  constexpr std::size_t kDigits = std::size_t{1} << kDigitBits;
  for (std::size_t p = 0; p < count; ++p) order_[p] = static_cast<std::uint32_t>(p);
  sort_scratch_.resize(count);
  std::vector<std::uint32_t> bucket(kDigits + 1);
  for (int shift = 0; shift < 64 && (largest_key >> shift) != 0; shift += kDigitBits) {
    std::fill(bucket.begin(), bucket.end(), 0u);
    for (const std::uint32_t p : order_) ++bucket[((key_[p] >> shift) & (kDigits - 1)) + 1];
    for (std::size_t d = 1; d <= kDigits; ++d) bucket[d] += bucket[d - 1];
    for (const std::uint32_t p : order_) sort_scratch_[bucket[(key_[p] >> shift) & (kDigits - 1)]++] = p;
    order_.swap(sort_scratch_);
  }
  // The occupied cells, in key order, and where each one's particles start.
  cell_start_.clear();
  for (std::size_t s = 0; s < count; ++s) {
    const std::uint64_t key = key_[order_[s]];
    if (cell_key_.empty() || key != cell_key_.back()) {
      cell_key_.push_back(key);
      cell_start_.push_back(static_cast<std::uint32_t>(s));
    }
    particle_cell_[order_[s]] = static_cast<std::uint32_t>(cell_key_.size() - 1);
  }
  cell_start_.push_back(static_cast<std::uint32_t>(count));
  // The x-rows of occupied cells (contiguous in key order) in an open-addressing table: row id
  // -> its first and end cell, so that a search finds a row in O(1) and only walks within it.
  std::size_t rows = 0;
  for (std::size_t cell = 0; cell < cell_key_.size(); ++cell) rows += cell == 0 || row_of(cell_key_[cell]) != row_of(cell_key_[cell - 1]);
  std::size_t slots = 16;
  while (slots < 2 * rows) slots *= 2;
  row_table_.assign(slots, RowSlot{});
  row_mask_ = slots - 1;
  for (std::uint32_t cell = 0; cell < cell_key_.size();) {
    const std::uint64_t row = row_of(cell_key_[cell]);
    std::uint32_t end = cell + 1;
    while (end < cell_key_.size() && row_of(cell_key_[end]) == row) ++end;
    std::size_t slot = row_hash(row) & row_mask_;
    while (row_table_[slot].end != 0) slot = (slot + 1) & row_mask_;
    row_table_[slot] = {row, cell, end};
    cell = end;
  }
}

CellList::RowRun CellList::row_run(std::uint64_t first, std::uint64_t last, std::uint32_t hint) const {
  RowRun run;
  if (dense_) {  // every cell is there, at its key
    run.cell_begin = static_cast<std::uint32_t>(first);
    run.cell_end = static_cast<std::uint32_t>(last + 1);
    run.begin = cell_start_[run.cell_begin];
    run.end = cell_start_[run.cell_end];
    return run;
  }
  // The row's occupied cells from the table, then the first at or after `first` in it: from
  // the hint (the same row's answer for the previous cell, on particles in cell order a step or
  // two behind) when it lies in the row, a binary search within the row beyond a few steps.
  const std::uint64_t row = row_of(first);
  std::size_t slot = row_hash(row) & row_mask_;
  while (row_table_[slot].end != 0 && row_table_[slot].row != row) slot = (slot + 1) & row_mask_;
  if (row_table_[slot].end == 0) {  // no occupied cell in this row
    run.cell_begin = run.cell_end = hint;
    run.begin = run.end = 0;
    return run;
  }
  const std::uint32_t row_begin = row_table_[slot].begin, row_end = row_table_[slot].end;
  std::uint32_t at = hint >= row_begin && hint <= row_end && (hint == row_begin || cell_key_[hint - 1] < first) ? hint : row_begin;
  constexpr std::uint32_t kSteps = 8;
  const std::uint32_t stop = std::min(row_end, at + kSteps);
  while (at < stop && cell_key_[at] < first) ++at;
  if (at == stop && at < row_end && cell_key_[at] < first)
    at = static_cast<std::uint32_t>(std::lower_bound(cell_key_.begin() + at, cell_key_.begin() + row_end, first) - cell_key_.begin());
  const std::uint32_t cells = row_end;
  run.cell_begin = run.cell_end = at;
  while (run.cell_end < cells && cell_key_[run.cell_end] <= last) ++run.cell_end;  // a row spans at most 2 kReach + 3 cells
  run.begin = cell_start_[run.cell_begin];
  run.end = cell_start_[run.cell_end];
  return run;
}

void CellList::fill_row_cache(RowCache& cache, std::uint32_t cell, long long ci, long long cj, long long ck) const {
  // x +- radius spans kReach cells each side of the particle's cell; one more each side covers
  // any particle of the cell whatever the round-off of cell_of, and each particle's own range
  // i0..i1 is cut from it (particle_row).
  cache.cell = cell;
  const long long low = std::max(ci - kReach - 1, 0LL), high = std::min(ci + kReach + 1, dims_[0] - 1);
  for (long long dk = -kReach; dk <= kReach; ++dk)
    for (long long dj = -kReach; dj <= kReach; ++dj) {
      const long long k = ck + dk, j = cj + dj;
      RowRun& run = cache.runs[static_cast<std::size_t>((dk + kReach) * kRows + dj + kReach)];
      if (k < 0 || k >= dims_[2] || j < 0 || j >= dims_[1]) run.cell_end = run.cell_begin;  // keep the hint
      else run = row_run(linear(low, j, k), linear(high, j, k), run.cell_begin);
    }
}

CellList::RowRun CellList::particle_row(const RowCache& cache, long long i0, long long i1, long long j, long long k, long long cj,
                                        long long ck) const {
  const std::uint64_t first_key = linear(i0, j, k), last_key = linear(i1, j, k);
  if (dense_) return row_run(first_key, last_key, 0);
  // The particle's own x-range within its cell's row: its cells' keys bound it.
  RowRun run = cache.runs[static_cast<std::size_t>((k - ck + kReach) * kRows + j - cj + kReach)];
  while (run.cell_begin < run.cell_end && cell_key_[run.cell_begin] < first_key) ++run.cell_begin;
  while (run.cell_end > run.cell_begin && cell_key_[run.cell_end - 1] > last_key) --run.cell_end;
  return run;
}

void CellList::neighbour_lists(const std::vector<Vec3>& positions, double radius, NeighbourLists& lists,
                               const std::vector<std::uint8_t>* passive) {
  if (radius > radius_ * (1.0 + 1e-12)) throw std::invalid_argument("cell list: search radius larger than the one it was built for");
  const std::size_t count = positions.size();
  if (count != order_.size()) throw std::invalid_argument("cell list: the positions are not the ones it was built from");
  if (passive != nullptr && passive->size() != count) throw std::invalid_argument("cell list: one passive flag per particle");
  const double radius_squared = radius * radius;
  // A cell is skipped when its box lies at least the radius away; the margin keeps a cell whose
  // computed bounds are off by round-off (the pair test below is exact either way).
  const double reach_squared = (radius + 1e-9 * cell_size_) * (radius + 1e-9 * cell_size_);
  static_assert(kReach == kCellsPerRadius, "a search reaches kCellsPerRadius cells each side");
  // Appends to `rows` (from `used` on, growing it as needed) every particle within the radius
  // of particle i, by increasing linear cell index (which, on particles in cell order, is
  // increasing particle index); returns the new used length. The cells of one x-row within
  // reach are contiguous in the cell order, so each row is one run of particles (per-cell
  // loops cost more than the pair tests at three particles a cell). Each candidate is written
  // and kept or overwritten by the next one without a branch: the pair test is right about
  // half the time, and its mispredictions had cost more than the arithmetic.
  const auto visit = [&](std::size_t i, std::vector<std::uint32_t>& rows, std::size_t used, RowCache& cache) {
    const Vec3& x = positions[i];
    const long long cj = cell_of(x[1], 1), ck = cell_of(x[2], 2);
    const long long i0 = cell_of(x[0] - radius, 0), i1 = cell_of(x[0] + radius, 0);
    if (!dense_ && cache.cell != particle_cell_[i]) fill_row_cache(cache, particle_cell_[i], cell_of(x[0], 0), cj, ck);
    for (long long k = std::max(ck - kReach, 0LL); k <= std::min(ck + kReach, dims_[2] - 1); ++k) {
      const double gz = gap(x[2], lower_[2] + static_cast<double>(k) * cell_size_, cell_size_);
      if (gz * gz >= reach_squared) continue;
      for (long long j = std::max(cj - kReach, 0LL); j <= std::min(cj + kReach, dims_[1] - 1); ++j) {
        const double gy = gap(x[1], lower_[1] + static_cast<double>(j) * cell_size_, cell_size_);
        if (gz * gz + gy * gy >= reach_squared) continue;
        const RowRun run = particle_row(cache, i0, i1, j, k, cj, ck);
        if (run.cell_begin == run.cell_end) continue;
        const std::uint32_t begin = cell_start_[run.cell_begin], end = cell_start_[run.cell_end];
        if (rows.size() < used + (end - begin)) rows.resize(std::max(2 * rows.size(), used + (end - begin)));
        std::uint32_t* out = rows.data();
        for (std::uint32_t s = begin; s < end; ++s) {
          const std::uint32_t other = order_[s];
          const double dx = x[0] - positions[other][0];
          const double dy = x[1] - positions[other][1];
          const double dz = x[2] - positions[other][2];
          const bool keep = (dx * dx + dy * dy + dz * dz < radius_squared) & (other != i);
          out[used] = other;
          used += keep ? 1 : 0;
        }
      }
    }
    return used;
  };
  // One pass, in groups of blocks: each block's rows go to the block's buffer (in parallel),
  // then the group's buffers are appended to the lists in block order. Only a group's rows
  // exist twice, so a build needs little more than the lists themselves (1 KB a particle in
  // all, docs/benchmarks.md); the lists keep their capacity from the last build.
  const std::size_t blocks = (count + kBlock - 1) / kBlock;
  block_rows_.resize(std::min(blocks, kBlocksPerGroup));
  lists.start.assign(count + 1, 0);
  lists.neighbours.clear();
  for (std::size_t group = 0; group < blocks; group += kBlocksPerGroup) {
    const std::size_t group_end = std::min(blocks, group + kBlocksPerGroup);
#pragma omp parallel for schedule(dynamic, 1)
    for (std::size_t b = group; b < group_end; ++b) {
      std::vector<std::uint32_t>& rows = block_rows_[b - group];
      std::size_t used = 0;
      RowCache cache;
      for (std::size_t i = b * kBlock; i < std::min(count, (b + 1) * kBlock); ++i) {
        const std::size_t first = used;
        // A passive particle's list is the transpose of the active ones' (below).
        if (passive == nullptr || (*passive)[i] == 0) used = visit(i, rows, used, cache);
        // Already sorted when the particles are in cell order (the solver's case).
        const auto row_begin = rows.begin() + static_cast<std::ptrdiff_t>(first), row_end = rows.begin() + static_cast<std::ptrdiff_t>(used);
        if (!std::is_sorted(row_begin, row_end)) std::sort(row_begin, row_end);
        lists.start[i + 1] = static_cast<std::uint32_t>(used - first);
      }
    }
    for (std::size_t b = group; b < group_end; ++b) append_block(lists, block_rows_[b - group], b, count);
  }
  for (std::size_t i = 0; i < count; ++i) lists.start[i + 1] += lists.start[i];
  if (passive != nullptr) add_passive_lists(lists, *passive);
}

void CellList::add_passive_lists(NeighbourLists& lists, const std::vector<std::uint8_t>& passive) {
  // The pair test is symmetric ((x_i - x_j)^2 is (x_j - x_i)^2 in floating point), so the
  // active particles a passive one lists are those that list it. Taken in increasing index,
  // they come out sorted, as a search of its own would list them, at the cost of the
  // active-passive pairs instead of a cell search per passive particle (wall particles are most
  // of a thin flow's particles: 22 a soil particle down the long path of docs/benchmarks.md).
  const std::size_t count = passive.size();
  std::vector<std::uint32_t> passive_count(count, 0);
  for (std::size_t i = 0; i < count; ++i)
    for (std::uint32_t k = lists.start[i]; k < lists.start[i + 1]; ++k) passive_count[lists.neighbours[k]] += passive[lists.neighbours[k]];
  // Move each active list to its place in the longer array, from the last one back, so that
  // no list is overwritten before it has moved.
  std::vector<std::uint32_t> start(count + 1, 0);
  for (std::size_t i = 0; i < count; ++i) start[i + 1] = start[i] + (lists.start[i + 1] - lists.start[i]) + passive_count[i];
  lists.neighbours.resize(start[count]);
  for (std::size_t i = count; i-- > 0;) {
    const std::uint32_t length = lists.start[i + 1] - lists.start[i];
    if (length > 0 && start[i] != lists.start[i])
      std::copy_backward(lists.neighbours.begin() + lists.start[i], lists.neighbours.begin() + lists.start[i] + length,
                         lists.neighbours.begin() + start[i] + length);
  }
  // passive_count becomes each passive list's fill position.
  for (std::size_t i = 0; i < count; ++i) passive_count[i] = start[i];
  for (std::size_t i = 0; i < count; ++i) {
    if (passive[i] != 0) continue;
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = lists.neighbours[k];
      if (passive[j] != 0) lists.neighbours[passive_count[j]++] = static_cast<std::uint32_t>(i);
    }
  }
  lists.start = std::move(start);
}

}  // namespace runout::sph
