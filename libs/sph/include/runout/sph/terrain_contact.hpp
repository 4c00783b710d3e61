#pragma once
/// \file
/// The rigid terrain in contact with the soil (docs/sph.md, "Terrain contact"): the gridded
/// surface, its wall particles (made up front by the caller, or near the flow at each list
/// build on a lattice), the normal push of the terrain's wall pairs and its Shepard average,
/// the Coulomb friction on the effective normal stress that acts on that push, and the guard
/// that puts a particle that ends a drift below the surface back onto it. The solver owns one,
/// given at construction, and calls it at its phases (solver.hpp).

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "runout/sph/cell_list.hpp"
#include "runout/sph/particles.hpp"
#include "runout/sph/terrain_surface.hpp"
#include "runout/sph/terrain_wall_lattice.hpp"

namespace runout::sph {

/// Coulomb friction of the terrain on the effective normal stress with velocity weakening
/// (docs/model.md; Lucas, Mangeney & Ampuero 2014, doi:10.1038/ncomms4417):
///   tau_b = -(sigma_n - u_f) mu(U),  mu(U) = mu_w + (mu_s - mu_w) / (1 + U / U_w),
/// mu = tan(delta), U the particle's speed along the terrain.
struct BasalFriction {
  double static_angle_rad = 0.0;    ///< delta_s (the paper: 30 deg)
  double weakened_angle_rad = 0.0;  ///< delta_w (the paper: 25 deg); = delta_s for none
  double weakening_speed = 1.0;     ///< U_w [m/s]
  /// mu(U).
  double coefficient(double speed) const;
};

/// Basal friction that varies over the plan: a north-up grid whose cells hold the index of
/// their law (0: `laws[0]`, the law outside every zone). Built by the scene from polygons.
struct FrictionZones {
  std::vector<BasalFriction> laws;
  double west = 0.0, north = 0.0;  ///< grid corner [m]
  double cell = 1.0;               ///< cell size [m]
  int columns = 0, rows = 0;
  std::vector<std::uint8_t> law_index;  ///< rows x columns, row 0 at the north edge
  /// The law at (x, y); laws[0] off the grid.
  const BasalFriction& at(double x, double y) const;
};

/// Counts of the guard (TerrainContact::enforce), added to the solver's status.
struct TerrainGuardCounts {
  std::uint64_t corrections = 0, violations = 0, outside = 0;
  std::array<std::uint64_t, 5> depths{};  ///< by depth below the plane, bins of kTerrainDepthBounds
};

/// Upper bounds of the guard's depth bins but the last [dx].
inline constexpr std::array<double, 4> kTerrainDepthBounds = {1e-3, 1e-2, 0.1, 0.5};

class TerrainContact {
 public:
  /// Contact with `surface` (not owned), one friction law or `zones` of laws, and the terrain's
  /// wall particles made by the caller or, with `walls_near_soil`, by remake_walls on that
  /// lattice: at each list build only in the columns the flow can reach (memory and list work
  /// then scale with the flow, not with the DEM). Terrain walls among the particles handed to
  /// the solver (those of a relaxation run) are dropped at the first build.
  /// \throws std::invalid_argument for a non-positive weakening speed, an empty or inconsistent
  /// zone grid, or a lattice without spacing, layers or density.
  TerrainContact(const TerrainSurface& surface, BasalFriction friction, std::optional<FrictionZones> zones = std::nullopt,
                 std::optional<TerrainWallLattice> walls_near_soil = std::nullopt);

  const TerrainSurface& surface() const { return *surface_; }
  /// Whether remake_walls makes the terrain's walls (else the caller made them all).
  bool makes_walls() const { return lattice_.has_value(); }

  /// Drops the terrain walls of the last build from `p` (the rest keep their order) and makes
  /// those of the lattice columns within `radius` in plan of a soil particle. `kept` receives
  /// the indices kept, in order, when any were dropped (empty otherwise), for the solver's own
  /// per-particle arrays. Returns the number of wall particles made.
  std::uint64_t remake_walls(Particles& p, double radius, std::vector<std::uint32_t>& kept) const;

  /// The momentum pass's record for soil particle i: the normal push of its terrain pairs
  /// [m/s^2] (in contact), or none.
  void resize(std::size_t count);
  void record_push(std::size_t i, double push) {
    push_[i] = push;
    in_contact_[i] = 1;
  }
  void record_no_contact(std::size_t i) {
    push_[i] = 0.0;
    in_contact_[i] = 0;
  }
  /// The push of a body several particles thick is noisy (positive and negative, summing to
  /// the weight); Coulomb friction on its positive part alone exceeded mu N. Its Shepard
  /// average over the particle's neighbours in contact is what friction acts on.
  /// \param volume m / rho per particle; \param pair_factor the deformation pass's (0 beyond the support).
  template <typename TKernel>
  void smooth_push(const Particles& p, const NeighbourLists& neighbours, const std::vector<double>& volume,
                   const std::vector<float>& pair_factor, double h);
  /// Coulomb friction over `dt` on the soil particles the smoothed push presses onto the
  /// terrain, on its effective part (the share u_f / sigma_nn the pore fluid carries taken out);
  /// static friction stops a particle rather than reversing it.
  void apply_friction(Particles& p, double dt) const;
  /// The guard: a soil particle below the surface goes back along the triangle's normal onto
  /// its plane (repeated where that lands below another triangle, finally straight up), and
  /// its inward normal velocity goes. \param depth_unit [m] of the depth bins.
  TerrainGuardCounts enforce(Particles& p, double depth_unit) const;

  /// The smoothed push per particle [m/s^2] (empty before the first step), which the next
  /// step's first half kick applies friction with: a checkpoint keeps it.
  const std::vector<double>& smoothed_push() const { return smoothed_push_; }
  void restore_smoothed_push(std::vector<double> push) { smoothed_push_ = std::move(push); }

 private:
  const TerrainSurface* surface_;
  BasalFriction friction_;
  FrictionZones zones_;  ///< used where it has laws
  std::optional<TerrainWallLattice> lattice_;
  std::vector<double> push_;            ///< normal acceleration from the terrain per particle [m/s^2]
  std::vector<double> smoothed_push_;   ///< its Shepard average over the contact layer
  std::vector<std::uint8_t> in_contact_;  ///< 1 where the particle has terrain wall neighbours
};

}  // namespace runout::sph
