#include "runout/sph/wall_particles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

namespace runout::sph {

namespace {

struct Site {
  std::uint32_t wall = 0;
  double depth = 0.0;  ///< how far behind its wall [m]
};

/// Packs lattice indices (each within +-2^20) into one key.
std::uint64_t key_of(long i, long j, long k) {
  constexpr long kBias = 1L << 20;
  return (static_cast<std::uint64_t>(i + kBias) << 42) | (static_cast<std::uint64_t>(j + kBias) << 21) |
         static_cast<std::uint64_t>(k + kBias);
}

/// The lattice site of a key.
Vec3 site_position(std::uint64_t key, double spacing) {
  constexpr long kBias = 1L << 20;
  constexpr std::uint64_t kMask = (1ULL << 21) - 1;
  const long i = static_cast<long>(key >> 42) - kBias, j = static_cast<long>((key >> 21) & kMask) - kBias,
             k = static_cast<long>(key & kMask) - kBias;
  return {(i + 0.5) * spacing, (j + 0.5) * spacing, (k + 0.5) * spacing};
}

}  // namespace

std::size_t add_plane_wall_particles(Particles& particles, const std::vector<PlaneWall>& walls, const Box3& domain,
                                     double spacing, int layers, double density) {
  if (!(spacing > 0)) throw std::invalid_argument("wall particles: spacing must be positive");
  if (layers < 1) throw std::invalid_argument("wall particles: at least one layer");
  for (int d = 0; d < 3; ++d)
    if (!(domain.min[d] < domain.max[d])) throw std::invalid_argument("wall particles: empty domain");
  const double thickness = layers * spacing;
  std::array<long, 3> lo{}, hi{};
  for (int d = 0; d < 3; ++d) {
    lo[d] = static_cast<long>(std::floor((domain.min[d] - thickness) / spacing));
    hi[d] = static_cast<long>(std::ceil((domain.max[d] + thickness) / spacing));
    if (std::abs(lo[d]) >= (1L << 20) || std::abs(hi[d]) >= (1L << 20))
      throw std::invalid_argument("wall particles: domain more than 2^20 spacings from the origin");
  }
  const auto signed_distance = [&](const PlaneWall& wall, const Vec3& x) {
    return (x[0] - wall.point[0]) * wall.normal[0] + (x[1] - wall.point[1]) * wall.normal[1] +
           (x[2] - wall.point[2]) * wall.normal[2];
  };
  std::unordered_map<std::uint64_t, Site> sites;
  for (std::uint32_t w = 0; w < walls.size(); ++w) {
    const PlaneWall& wall = walls[w];
    // Restrict the scan along an axis the wall is normal to: its slab is thin there.
    std::array<long, 3> from = lo, to = hi;
    for (int d = 0; d < 3; ++d) {
      if (std::abs(std::abs(wall.normal[d]) - 1.0) > 1e-12) continue;
      const double near = wall.point[d], far = wall.point[d] - wall.normal[d] * thickness;
      from[d] = std::max(lo[d], static_cast<long>(std::floor(std::min(near, far) / spacing)) - 1);
      to[d] = std::min(hi[d], static_cast<long>(std::ceil(std::max(near, far) / spacing)) + 1);
    }
    for (long k = from[2]; k < to[2]; ++k)
      for (long j = from[1]; j < to[1]; ++j)
        for (long i = from[0]; i < to[0]; ++i) {
          const Vec3 x = {(i + 0.5) * spacing, (j + 0.5) * spacing, (k + 0.5) * spacing};
          const double depth = -signed_distance(wall, x);
          if (depth <= 0.0 || depth >= thickness) continue;
          auto [entry, inserted] = sites.try_emplace(key_of(i, j, k), Site{w, depth});
          if (!inserted && depth < entry->second.depth) entry->second = {w, depth};
        }
  }
  // Drop sites too deep behind some wall (outside a corner of the box), then add in lattice
  // order so that the result does not depend on hashing.
  std::vector<std::pair<std::uint64_t, Site>> kept;
  kept.reserve(sites.size());
  for (const auto& [key, site] : sites) {
    const Vec3 x = site_position(key, spacing);
    bool too_deep = false;
    for (const auto& wall : walls) too_deep = too_deep || -signed_distance(wall, x) >= thickness;
    if (!too_deep) kept.emplace_back(key, site);
  }
  std::sort(kept.begin(), kept.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const double mass = density * spacing * spacing * spacing;
  for (const auto& [key, site] : kept) particles.add_wall(site_position(key, spacing), mass, density, site.wall);
  return kept.size();
}

TerrainWallLattice TerrainWallLattice::over(const Box3& domain, double spacing, int layers, double density) {
  if (!(spacing > 0)) throw std::invalid_argument("wall particles: spacing must be positive");
  if (layers < 1) throw std::invalid_argument("wall particles: at least one layer");
  if (!(density > 0)) throw std::invalid_argument("wall particles: density must be positive");
  const double thickness = layers * spacing;
  TerrainWallLattice lattice;
  lattice.spacing = spacing;
  lattice.layers = layers;
  lattice.density = density;
  const double bounds[4] = {std::floor((domain.min[0] - thickness) / spacing), std::ceil((domain.max[0] + thickness) / spacing),
                            std::floor((domain.min[1] - thickness) / spacing), std::ceil((domain.max[1] + thickness) / spacing)};
  for (const double bound : bounds)
    if (!(std::abs(bound) < 1073741824.0))  // 2^30; also refuses NaN
      throw std::invalid_argument("wall particles: the plan lies more than 2^30 spacings from the origin");
  lattice.first_column = static_cast<long>(bounds[0]);
  lattice.end_column = static_cast<long>(bounds[1]);
  lattice.first_row = static_cast<long>(bounds[2]);
  lattice.end_row = static_cast<long>(bounds[3]);
  return lattice;
}

std::size_t TerrainWallLattice::add_column(Particles& particles, const TerrainSurface& terrain, long i, long j) const {
  const double x = (i + 0.5) * spacing, y = (j + 0.5) * spacing;
  TerrainSurface::Sample surface;
  if (!terrain.sample(x, y, surface)) return 0;
  // Vertical depth of a layer `layers` dx thick along the normal; a near-vertical face gets at
  // most four times that (its neighbours' columns carry the rest).
  const double depth = layers * spacing / std::max(surface.normal[2], 0.25);
  // Each column starts half a spacing below the surface, as a plane wall's first layer does: on
  // a global lattice the top site could lie just under the surface, and soil the guard puts
  // onto the surface would then sit on top of it.
  const double mass = density * spacing * spacing * spacing;
  std::size_t added = 0;
  for (int k = 0; (k + 0.5) * spacing < depth; ++k) {
    particles.add_wall({x, y, surface.height - (k + 0.5) * spacing}, mass, density, kTerrainWall);
    ++added;
  }
  return added;
}

std::size_t add_terrain_wall_particles(Particles& particles, const TerrainSurface& terrain, const Box3& domain, double spacing,
                                       int layers, double density) {
  const TerrainWallLattice lattice = TerrainWallLattice::over(domain, spacing, layers, density);
  std::size_t added = 0;
  for (long j = lattice.first_row; j < lattice.end_row; ++j)
    for (long i = lattice.first_column; i < lattice.end_column; ++i) added += lattice.add_column(particles, terrain, i, j);
  return added;
}

}  // namespace runout::sph
