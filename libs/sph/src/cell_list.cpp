#include "runout/sph/cell_list.hpp"

#include <algorithm>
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

/// Distance [m] from `x` to the interval [low, low + width] along one axis (0 inside).
double gap(double x, double low, double width) {
  if (x < low) return low - x;
  if (x > low + width) return x - low - width;
  return 0.0;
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
  long long cells = 1;
  for (int d = 0; d < 3; ++d) {
    dims_[d] = static_cast<long long>(std::floor((upper[d] - lower_[d]) / cell_size_)) + 1;
    cells *= dims_[d];
    if (cells > (1LL << 31)) throw std::invalid_argument("cell list: more than 2^31 cells; the particles are too spread out");
  }
  // Counting sort by linear cell index.
  std::vector<std::uint32_t> cell_index(positions.size());
  cell_start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  for (std::size_t p = 0; p < positions.size(); ++p) {
    const auto& x = positions[p];
    cell_index[p] = static_cast<std::uint32_t>(linear(cell_of(x[0], 0), cell_of(x[1], 1), cell_of(x[2], 2)));
    ++cell_start_[cell_index[p] + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  order_.resize(positions.size());
  std::vector<std::uint32_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t p = 0; p < positions.size(); ++p) order_[cursor[cell_index[p]]++] = static_cast<std::uint32_t>(p);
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
  constexpr long long kReach = kCellsPerRadius;
  // Cells holding at least one active particle.
  std::vector<std::uint8_t> active_cell;
  if (passive != nullptr) {
    active_cell.assign(cell_start_.size() - 1, 0);
    for (std::size_t cell = 0; cell + 1 < cell_start_.size(); ++cell)
      for (std::uint32_t s = cell_start_[cell]; s < cell_start_[cell + 1] && !active_cell[cell]; ++s)
        active_cell[cell] = (*passive)[order_[s]] == 0;
  }
  // Appends to `rows` (from `used` on, growing it as needed) every particle within the radius
  // of particle i, by increasing linear cell index (which, on particles in cell order, is
  // increasing particle index); returns the new used length. The cells of one x-row within
  // reach are contiguous in the cell order, so each row is one run of particles (per-cell
  // loops cost more than the pair tests at three particles a cell). Each candidate is written
  // and kept or overwritten by the next one without a branch: the pair test is right about
  // half the time, and its mispredictions had cost more than the arithmetic.
  const auto visit = [&](std::size_t i, std::vector<std::uint32_t>& rows, std::size_t used) {
    const Vec3& x = positions[i];
    const bool only_active = passive != nullptr && (*passive)[i] != 0;
    const long long cj = cell_of(x[1], 1), ck = cell_of(x[2], 2);
    const long long i0 = cell_of(x[0] - radius, 0), i1 = cell_of(x[0] + radius, 0);
    for (long long k = std::max(ck - kReach, 0LL); k <= std::min(ck + kReach, dims_[2] - 1); ++k) {
      const double gz = gap(x[2], lower_[2] + static_cast<double>(k) * cell_size_, cell_size_);
      if (gz * gz >= reach_squared) continue;
      for (long long j = std::max(cj - kReach, 0LL); j <= std::min(cj + kReach, dims_[1] - 1); ++j) {
        const double gy = gap(x[1], lower_[1] + static_cast<double>(j) * cell_size_, cell_size_);
        if (gz * gz + gy * gy >= reach_squared) continue;
        const auto first_cell = static_cast<std::size_t>(linear(i0, j, k)), last_cell = static_cast<std::size_t>(linear(i1, j, k));
        if (only_active) {
          bool any = false;
          for (std::size_t cell = first_cell; cell <= last_cell && !any; ++cell) any = active_cell[cell] != 0;
          if (!any) continue;
        }
        const std::uint32_t begin = cell_start_[first_cell], end = cell_start_[last_cell + 1];
        if (rows.size() < used + (end - begin)) rows.resize(std::max(2 * rows.size(), used + (end - begin)));
        std::uint32_t* out = rows.data();
        for (std::uint32_t s = begin; s < end; ++s) {
          const std::uint32_t other = order_[s];
          const double dx = x[0] - positions[other][0];
          const double dy = x[1] - positions[other][1];
          const double dz = x[2] - positions[other][2];
          const bool keep = (dx * dx + dy * dy + dz * dz < radius_squared) & (other != i) & !(only_active && (*passive)[other] != 0);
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
      for (std::size_t i = b * kBlock; i < std::min(count, (b + 1) * kBlock); ++i) {
        const std::size_t first = used;
        used = visit(i, rows, used);
        // Already sorted when the particles are in cell order (the solver's case).
        const auto row_begin = rows.begin() + static_cast<std::ptrdiff_t>(first), row_end = rows.begin() + static_cast<std::ptrdiff_t>(used);
        if (!std::is_sorted(row_begin, row_end)) std::sort(row_begin, row_end);
        lists.start[i + 1] = static_cast<std::uint32_t>(used - first);
      }
    }
    for (std::size_t b = group; b < group_end; ++b) {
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
      lists.neighbours.insert(lists.neighbours.end(), block_rows_[b - group].begin(),
                              block_rows_[b - group].begin() + static_cast<std::ptrdiff_t>(used));
    }
  }
  for (std::size_t i = 0; i < count; ++i) lists.start[i + 1] += lists.start[i];
}

}  // namespace runout::sph
