#pragma once
/// \file
/// Wall particles for planar walls (Adami, Hu & Adams 2012, doi:10.1016/j.jcp.2012.05.005):
/// fixed particles behind each plane, deep enough to complete the kernel support of every soil
/// particle next to it.

#include <cstddef>
#include <vector>

#include "runout/sph/box.hpp"
#include "runout/sph/particles.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/terrain_surface.hpp"
#include "runout/sph/terrain_wall_lattice.hpp"

namespace runout::sph {

/// Adds wall particles for `walls` to `particles` and returns how many.
///
/// Sites are the lattice x = (i + 1/2) dx, y = (j + 1/2) dx, z = (k + 1/2) dx of the local
/// frame (the fill stage's lattice, so walls on multiples of dx sit half a spacing from the
/// soil). A site becomes a wall particle when it lies behind at least one wall by less than
/// `layers` dx, behind no wall by more than that (so a box's outside stays empty), and inside
/// `domain` grown by `layers` dx. A site behind several walls (a corner) is added once and
/// belongs to the wall it is least deep behind. Each particle has mass density dx^3.
/// \throws std::invalid_argument for a non-positive spacing, layers < 1 or an empty domain.
std::size_t add_plane_wall_particles(Particles& particles, const std::vector<PlaneWall>& walls, const Box3& domain,
                                     double spacing, int layers, double density);

/// Adds the wall particles that carry `terrain` (wall index kTerrainWall) and returns how many:
/// in every lattice column (i + 1/2) dx, (j + 1/2) dx over the plan of `domain` grown by
/// `layers` dx where the terrain is defined, the sites z = surface - (k + 1/2) dx (each column
/// follows the surface, so its top site is half a spacing below it, and the particles still
/// fill the volume at one per dx^3) down to `layers` dx measured along the surface's normal
/// (so steep terrain gets deeper columns: layers dx / n_z vertically, n_z taken as at least 1/4).
std::size_t add_terrain_wall_particles(Particles& particles, const TerrainSurface& terrain, const Box3& domain, double spacing,
                                       int layers, double density);

}  // namespace runout::sph
