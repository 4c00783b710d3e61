#include "runout/sph/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace runout::sph {

std::array<long long, 3> CellList::cell_of(const Vec3& position) const {
  std::array<long long, 3> cell;
  for (int d = 0; d < 3; ++d)
    cell[d] = std::clamp(static_cast<long long>(std::floor((position[d] - lower_[d]) / cell_size_)), 0LL, dims_[d] - 1);
  return cell;
}

void CellList::build(const std::vector<Vec3>& positions, double cell_size) {
  if (!(cell_size > 0)) throw std::invalid_argument("cell list: cell size must be positive");
  cell_size_ = cell_size;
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
  }
  if (cells > (1LL << 31)) throw std::invalid_argument("cell list: more than 2^31 cells; the particles are too spread out");
  // Counting sort by linear cell index.
  std::vector<std::uint32_t> cell_index(positions.size());
  cell_start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  for (std::size_t p = 0; p < positions.size(); ++p) {
    const auto c = cell_of(positions[p]);
    cell_index[p] = static_cast<std::uint32_t>(linear(c[0], c[1], c[2]));
    ++cell_start_[cell_index[p] + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  order_.resize(positions.size());
  std::vector<std::uint32_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t p = 0; p < positions.size(); ++p) order_[cursor[cell_index[p]]++] = static_cast<std::uint32_t>(p);
}

void CellList::neighbour_lists(const std::vector<Vec3>& positions, double radius, NeighbourLists& lists,
                               const std::vector<std::uint8_t>* passive) const {
  if (radius > cell_size_ * (1.0 + 1e-12)) throw std::invalid_argument("cell list: radius larger than the cell size");
  const std::size_t count = positions.size();
  if (passive != nullptr && passive->size() != count) throw std::invalid_argument("cell list: one passive flag per particle");
  const double radius_squared = radius * radius;
  std::vector<std::uint32_t> counts(count, 0);
  // Cells holding at least one active particle.
  std::vector<std::uint8_t> active_cell;
  if (passive != nullptr) {
    active_cell.assign(cell_start_.size() - 1, 0);
    for (std::size_t cell = 0; cell + 1 < cell_start_.size(); ++cell)
      for (std::uint32_t s = cell_start_[cell]; s < cell_start_[cell + 1] && !active_cell[cell]; ++s)
        active_cell[cell] = (*passive)[order_[s]] == 0;
  }
  const auto near_active = [&](const std::array<long long, 3>& c) {
    for (long long k = std::max(c[2] - 1, 0LL); k <= std::min(c[2] + 1, dims_[2] - 1); ++k)
      for (long long j = std::max(c[1] - 1, 0LL); j <= std::min(c[1] + 1, dims_[1] - 1); ++j)
        for (long long i = std::max(c[0] - 1, 0LL); i <= std::min(c[0] + 1, dims_[0] - 1); ++i)
          if (active_cell[static_cast<std::size_t>(linear(i, j, k))]) return true;
    return false;
  };
  // Two passes over the same loop: count, then fill; each particle writes only its own row,
  // so the result does not depend on the thread schedule.
  const auto visit = [&](std::size_t i, auto&& emit) {
    const auto c = cell_of(positions[i]);
    const bool only_active = passive != nullptr && (*passive)[i] != 0;
    if (only_active && !near_active(c)) return;
    for (long long dk = -1; dk <= 1; ++dk) {
      const long long k = c[2] + dk;
      if (k < 0 || k >= dims_[2]) continue;
      for (long long dj = -1; dj <= 1; ++dj) {
        const long long j = c[1] + dj;
        if (j < 0 || j >= dims_[1]) continue;
        for (long long di = -1; di <= 1; ++di) {
          const long long ii = c[0] + di;
          if (ii < 0 || ii >= dims_[0]) continue;
          const long long cell = linear(ii, j, k);
          for (std::uint32_t s = cell_start_[cell]; s < cell_start_[cell + 1]; ++s) {
            const std::uint32_t other = order_[s];
            if (other == i || (only_active && (*passive)[other] != 0)) continue;
            const double dx = positions[i][0] - positions[other][0];
            const double dy = positions[i][1] - positions[other][1];
            const double dz = positions[i][2] - positions[other][2];
            if (dx * dx + dy * dy + dz * dz < radius_squared) emit(other);
          }
        }
      }
    }
  };
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < count; ++i) {
    std::uint32_t n = 0;
    visit(i, [&](std::uint32_t) { ++n; });
    counts[i] = n;
  }
  lists.start.assign(count + 1, 0);
  for (std::size_t i = 0; i < count; ++i) lists.start[i + 1] = lists.start[i] + counts[i];
  lists.neighbours.resize(lists.start[count]);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < count; ++i) {
    std::uint32_t* row = lists.neighbours.data() + lists.start[i];
    std::uint32_t n = 0;
    visit(i, [&](std::uint32_t other) { row[n++] = other; });
    std::sort(row, row + n);
  }
}

}  // namespace runout::sph
