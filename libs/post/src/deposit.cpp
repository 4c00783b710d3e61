#include "runout/post/deposit.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace runout::post {

namespace {

/// Calls share(cell, volume placed in it) for every cell a particle's footprint overlaps;
/// returns the volume placed off the grid.
template <typename TShare>
double spread(const Point3& position, double volume, double footprint, const io::GridGeometry& grid, TShare&& share) {
  const double half = 0.5 * footprint;
  // The footprint in cell units: columns from the west edge, rows from the north edge.
  const double west = (position[0] - half - grid.origin_x) / grid.cell_width;
  const double east = (position[0] + half - grid.origin_x) / grid.cell_width;
  const double north = (grid.origin_y - (position[1] + half)) / grid.cell_height;
  const double south = (grid.origin_y - (position[1] - half)) / grid.cell_height;
  const double density = volume / (footprint * footprint);  // volume per plan area [m]
  double placed = 0.0;
  for (long row = std::max(0L, static_cast<long>(std::floor(north))); row < std::min<long>(grid.rows, static_cast<long>(std::ceil(south)));
       ++row) {
    const double dy = (std::min(south, row + 1.0) - std::max(north, static_cast<double>(row))) * grid.cell_height;
    if (dy <= 0) continue;
    for (long column = std::max(0L, static_cast<long>(std::floor(west))); column < std::min<long>(grid.columns, static_cast<long>(std::ceil(east)));
         ++column) {
      const double dx = (std::min(east, column + 1.0) - std::max(west, static_cast<double>(column))) * grid.cell_width;
      if (dx <= 0) continue;
      const double part = density * dx * dy;
      share(grid.index(static_cast<int>(column), static_cast<int>(row)), part);
      placed += part;
    }
  }
  return volume - placed;
}

void check(const std::vector<Point3>& positions, const std::vector<double>& volume, double footprint, const io::GridGeometry& grid) {
  if (positions.size() != volume.size()) throw std::invalid_argument("deposit: one volume per particle");
  if (!(footprint > 0) || grid.columns <= 0 || grid.rows <= 0) throw std::invalid_argument("deposit: empty grid or footprint");
}

}  // namespace

double deposit_cell_size(double dem_cell, double dx) {
  if (!(dem_cell > 0) || !(dx > 0)) throw std::invalid_argument("deposit: cell sizes must be positive");
  // A relative slack of 1e-9 keeps a DEM cell of exactly k dx at k parts despite round-off.
  if (dem_cell >= dx) return dem_cell / std::max(1.0, std::floor(dem_cell / dx * (1.0 + 1e-9)));
  return dem_cell * std::ceil(dx / dem_cell * (1.0 - 1e-9));
}

std::vector<double> deposit_thickness(const std::vector<Point3>& positions, const std::vector<double>& volume, double footprint,
                                      const io::GridGeometry& grid, double* outside_volume) {
  check(positions, volume, footprint, grid);
  std::vector<double> cell_volume(grid.cell_count(), 0.0);
  double outside = 0.0;
  for (std::size_t n = 0; n < positions.size(); ++n)
    outside += spread(positions[n], volume[n], footprint, grid, [&](std::size_t k, double part) { cell_volume[k] += part; });
  if (outside_volume != nullptr) *outside_volume = outside;
  const double cell_area = grid.cell_width * grid.cell_height;
  for (double& v : cell_volume) v /= cell_area;
  return cell_volume;
}

std::vector<double> volume_weighted_mean(const std::vector<Point3>& positions, const std::vector<double>& volume,
                                         const std::vector<double>& value, double footprint, const io::GridGeometry& grid) {
  check(positions, volume, footprint, grid);
  if (value.size() != positions.size()) throw std::invalid_argument("deposit: one value per particle");
  std::vector<double> weight(grid.cell_count(), 0.0), sum(grid.cell_count(), 0.0);
  for (std::size_t n = 0; n < positions.size(); ++n)
    spread(positions[n], volume[n], footprint, grid, [&](std::size_t k, double part) {
      weight[k] += part;
      sum[k] += part * value[n];
    });
  for (std::size_t k = 0; k < sum.size(); ++k) sum[k] = weight[k] > 0 ? sum[k] / weight[k] : std::numeric_limits<double>::quiet_NaN();
  return sum;
}

io::GridGeometry grid_around(const std::vector<Point3>& positions, double footprint, double cell, double anchor_x, double anchor_y) {
  if (positions.empty() || !(cell > 0)) throw std::invalid_argument("deposit: no particles or no cell size");
  double min_x = INFINITY, max_x = -INFINITY, min_y = INFINITY, max_y = -INFINITY;
  for (const auto& p : positions) {
    min_x = std::min(min_x, p[0]);
    max_x = std::max(max_x, p[0]);
    min_y = std::min(min_y, p[1]);
    max_y = std::max(max_y, p[1]);
  }
  const double margin = 0.5 * footprint + cell;
  io::GridGeometry grid;
  grid.cell_width = grid.cell_height = cell;
  grid.origin_x = anchor_x + std::floor((min_x - margin - anchor_x) / cell) * cell;
  grid.origin_y = anchor_y + std::ceil((max_y + margin - anchor_y) / cell) * cell;
  grid.columns = static_cast<int>(std::ceil((max_x + margin - grid.origin_x) / cell));
  grid.rows = static_cast<int>(std::ceil((grid.origin_y - (min_y - margin)) / cell));
  return grid;
}

std::vector<double> terrain_elevation(const TriangleMesh& mesh, const io::GridGeometry& grid) {
  std::vector<double> elevation(grid.cell_count(), std::numeric_limits<double>::quiet_NaN());
  for (const auto& triangle : mesh.triangles) {
    std::array<std::array<double, 3>, 3> corner;
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) corner[k][d] = mesh.vertices[triangle[k]][d] + mesh.origin[d];
    const double min_x = std::min({corner[0][0], corner[1][0], corner[2][0]}), max_x = std::max({corner[0][0], corner[1][0], corner[2][0]});
    const double min_y = std::min({corner[0][1], corner[1][1], corner[2][1]}), max_y = std::max({corner[0][1], corner[1][1], corner[2][1]});
    // Cells whose centres lie in the triangle's bounding box.
    const long first_column = std::max(0L, static_cast<long>(std::ceil((min_x - grid.origin_x) / grid.cell_width - 0.5)));
    const long last_column = std::min<long>(grid.columns - 1, static_cast<long>(std::floor((max_x - grid.origin_x) / grid.cell_width - 0.5)));
    const long first_row = std::max(0L, static_cast<long>(std::ceil((grid.origin_y - max_y) / grid.cell_height - 0.5)));
    const long last_row = std::min<long>(grid.rows - 1, static_cast<long>(std::floor((grid.origin_y - min_y) / grid.cell_height - 0.5)));
    const double area = (corner[1][0] - corner[0][0]) * (corner[2][1] - corner[0][1]) - (corner[2][0] - corner[0][0]) * (corner[1][1] - corner[0][1]);
    if (!(std::abs(area) > 0)) continue;  // a vertical or degenerate triangle covers no plan area
    for (long row = first_row; row <= last_row; ++row)
      for (long column = first_column; column <= last_column; ++column) {
        const double x = grid.centre_x(static_cast<int>(column)), y = grid.centre_y(static_cast<int>(row));
        // Barycentric weights of the centre; a small tolerance so centres on shared edges count.
        const double w1 = ((x - corner[0][0]) * (corner[2][1] - corner[0][1]) - (corner[2][0] - corner[0][0]) * (y - corner[0][1])) / area;
        const double w2 = ((corner[1][0] - corner[0][0]) * (y - corner[0][1]) - (x - corner[0][0]) * (corner[1][1] - corner[0][1])) / area;
        const double w0 = 1.0 - w1 - w2;
        if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
        elevation[grid.index(static_cast<int>(column), static_cast<int>(row))] = w0 * corner[0][2] + w1 * corner[1][2] + w2 * corner[2][2];
      }
  }
  return elevation;
}

RunoutMetrics runout_metrics(const std::vector<Point3>& start, const std::vector<Point3>& end, const std::vector<double>& mass,
                             const std::vector<char>& in_deposit) {
  if (start.size() != end.size() || start.size() != mass.size() || start.empty() ||
      (!in_deposit.empty() && in_deposit.size() != start.size()))
    throw std::invalid_argument("runout metrics: start, end and mass of the same particles");
  RunoutMetrics m;
  std::size_t crown = 0;
  for (std::size_t n = 0; n < start.size(); ++n) {
    double squared = 0.0;
    for (int d = 0; d < 3; ++d) {
      squared += (end[n][d] - start[n][d]) * (end[n][d] - start[n][d]);
      m.centre_start[d] += mass[n] * start[n][d];
      m.centre_end[d] += mass[n] * end[n][d];
    }
    m.mass += mass[n];
    m.largest_displacement = std::max(m.largest_displacement, std::sqrt(squared));
    m.largest_drop = std::max(m.largest_drop, start[n][2] - end[n][2]);
    if (start[n][2] > start[crown][2]) crown = n;
  }
  double centre_squared = 0.0;
  for (int d = 0; d < 3; ++d) {
    m.centre_start[d] /= m.mass;
    m.centre_end[d] /= m.mass;
    centre_squared += (m.centre_end[d] - m.centre_start[d]) * (m.centre_end[d] - m.centre_start[d]);
  }
  m.centre_displacement = std::sqrt(centre_squared);
  m.equivalent_friction_angle_deg =
      m.largest_displacement > 0 ? std::atan2(m.largest_drop, m.largest_displacement) * 180.0 / std::numbers::pi : 0.0;
  m.crown = start[crown];
  double farthest = -1.0;
  for (std::size_t n = 0; n < end.size(); ++n) {
    if (!in_deposit.empty() && !in_deposit[n]) continue;
    const double plan = std::hypot(end[n][0] - m.crown[0], end[n][1] - m.crown[1]);
    if (plan > farthest) {
      farthest = plan;
      m.toe = end[n];
    }
  }
  if (farthest > 0) {
    m.fahrboeschung = (m.crown[2] - m.toe[2]) / farthest;
    m.fahrboeschung_angle_deg = std::atan(m.fahrboeschung) * 180.0 / std::numbers::pi;
  }
  return m;
}

}  // namespace runout::post
