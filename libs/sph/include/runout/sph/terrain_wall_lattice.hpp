#pragma once
/// \file
/// The lattice of the terrain's wall particles (Adami, Hu & Adams 2012: fixed dummy particles
/// whose stress and velocity are extrapolated from the soil), column by column, so that a
/// solver can make them only where the flow is.

#include <cstddef>

#include "runout/sph/box.hpp"
#include "runout/sph/particles.hpp"
#include "runout/sph/terrain_surface.hpp"

namespace runout::sph {

/// The lattice columns of add_terrain_wall_particles, to make the terrain's wall particles one
/// column at a time (the solver makes only those within reach of soil: TerrainContact::
/// remake_walls). Column (i, j) stands at ((i + 1/2) dx, (j + 1/2) dx).
struct TerrainWallLattice {
  double spacing = 0.0;  ///< dx [m]
  int layers = 0;        ///< wall thickness in dx, along the surface's normal
  double density = 0.0;  ///< of each wall particle [kg/m^3]; its mass is density dx^3
  long first_column = 0, end_column = 0;  ///< i in [first_column, end_column)
  long first_row = 0, end_row = 0;        ///< j in [first_row, end_row)

  /// The columns over the plan of `domain` grown by `layers` dx, as add_terrain_wall_particles
  /// covers it. \throws std::invalid_argument for a non-positive spacing or density, layers < 1,
  /// or a plan more than 2^30 spacings from the origin.
  static TerrainWallLattice over(const Box3& domain, double spacing, int layers, double density);
  /// Appends the wall particles of column (i, j) (none where the terrain is not defined) and
  /// returns how many.
  std::size_t add_column(Particles& particles, const TerrainSurface& terrain, long i, long j) const;
};

}  // namespace runout::sph
