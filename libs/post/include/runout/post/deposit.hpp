#pragma once
/// \file
/// What a run leaves behind, computed from particles alone (no files): the deposit thickness
/// on a raster grid and the runout metrics of docs/model.md ("Runout metrics").

#include <array>
#include <vector>

#include "runout/core/triangle_mesh.hpp"
#include "runout/io/raster.hpp"

namespace runout::post {

using Point3 = std::array<double, 3>;

/// Thickness [m] per cell of `grid` (row-major, row 0 at the north edge) of particles at plan
/// positions `x, y` (the grid's coordinates) with volumes `volume` [m^3]. Each particle's
/// volume is spread evenly over a square of side `footprint` [m] (the particle spacing dx)
/// centred on it and shared among the cells by the area each overlaps, so the raster holds
/// every particle's volume exactly, except the part of a footprint beyond the grid, which is
/// returned in `outside_volume` [m^3]. Projection is vertical: on sloping terrain the
/// thickness is the vertical one, as the fill stage's.
std::vector<double> deposit_thickness(const std::vector<Point3>& positions, const std::vector<double>& volume, double footprint,
                                      const io::GridGeometry& grid, double* outside_volume = nullptr);

/// Per cell, the mean of `value` over the particles weighted by the volume each places in the
/// cell (the footprint sharing of deposit_thickness); NaN where no particle places any.
std::vector<double> volume_weighted_mean(const std::vector<Point3>& positions, const std::vector<double>& volume,
                                         const std::vector<double>& value, double footprint, const io::GridGeometry& grid);

/// The deposit rasters' cell [m] on a DEM of `dem_cell` [m] for particles at spacing `dx` [m]:
/// the smallest cell at least dx that is the DEM's cell divided or multiplied by a whole number,
/// so the two lattices nest. A cell finer than dx shows single particles' footprints and the
/// gaps between them (docs/stages/post.md, "Grid": on a disordered layer at dx 14 m the
/// thickness varies by 27% from cell to cell on 10 m cells and 14% on 20 m ones).
double deposit_cell_size(double dem_cell, double dx);

/// The smallest grid of `cell` [m] cells, with edges at anchor + multiples of `cell` (the
/// DEM's lattice, so that its cells nest in the DEM's), that holds every particle's footprint
/// with one cell of margin.
io::GridGeometry grid_around(const std::vector<Point3>& positions, double footprint, double cell, double anchor_x = 0.0,
                             double anchor_y = 0.0);

/// The terrain's elevation [m] at every cell centre of `grid` (world coordinates, the mesh's
/// CRS), linear on its triangles; NaN where no triangle lies under the centre.
std::vector<double> terrain_elevation(const TriangleMesh& mesh, const io::GridGeometry& grid);

/// docs/model.md's runout figures from the start and end positions of the same particles.
struct RunoutMetrics {
  double largest_displacement = 0;  ///< L_M = max |x(t) - x(0)| [m]
  double largest_drop = 0;          ///< H_M = max z(0) - z(t) [m]
  double equivalent_friction_angle_deg = 0;  ///< atan(H_M / L_M)
  Point3 crown{};                   ///< start position of the highest particle (the source's crown)
  Point3 toe{};                     ///< end position of the particle farthest (in plan) from the crown
  double fahrboeschung = 0;         ///< H / L from the crown to the toe: (z_crown - z_toe) / plan distance
  double fahrboeschung_angle_deg = 0;
  Point3 centre_start{}, centre_end{};  ///< mass-weighted centres [m]
  double centre_displacement = 0;   ///< |centre_end - centre_start| [m]
  double mass = 0;                  ///< [kg]
};
/// \param[in] in_deposit optional flag per particle: only flagged particles can be the toe
/// (e.g. those standing on a cell above the outline threshold, so that a lone particle far
/// away does not set the Fahrboeschung); empty = all.
RunoutMetrics runout_metrics(const std::vector<Point3>& start, const std::vector<Point3>& end, const std::vector<double>& mass,
                             const std::vector<char>& in_deposit = {});

}  // namespace runout::post
