#pragma once
/// \file
/// The stress-based SPH solver (Bui et al. 2008, doi:10.1002/nag.688; Gray, Monaghan & Swift
/// 2001, doi:10.1016/S0045-7825(01)00254-7), with the sign convention of docs/model.md (tension
/// positive). Per soil particle i, with W_ij = W(|x_i - x_j|, h) and grad_i W_ij:
///   continuity      d rho_i / dt = rho_i sum_j V_j (v_i - v_j) . grad_i W_ij  [+ delta h c D_i, see SolverSettings]
///                   (V_j = m_j / rho_j: the rate is relative, so particles of unequal mass -- the fill's
///                   truncated top layer spans 25x in volume -- do not drive a light one's density
///                   towards zero, as the m_j form did on real terrain)
///                   (with the corrected gradient, see SolverSettings: d rho_i / dt = -rho_i tr(L_i), L_i corrected)
///   velocity grad.  L_i = sum_j (m_j / rho_j) (v_j - v_i) (x) grad_i W_ij
///   momentum        d v_i / dt = sum_j m_j (sigma_i / rho_i^2 + sigma_j / rho_j^2 - Pi_ij I [+ f^n (R_i + R_j)]) grad_i W_ij
///                   + g - xi v_i
/// with Monaghan's artificial viscosity Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij for
/// approaching pairs, mu_ij = h v_ij . x_ij / (|x_ij|^2 + 0.01 h^2), and an optional damping xi
/// for dynamic relaxation. Stress follows the particle's constitutive model (Jaumann rate).
///
/// Time integration: kick-drift-kick leapfrog (second order in x and v): v half-step from
/// a(n); x(n+1) from it; L and d rho/dt from the half-step velocity at x(n+1); rho and sigma
/// advanced over dt; a(n+1) from sigma(n+1); second half kick. dt adapts to
///   dt = min(C_cfl h / max(c_i + |v_i|), C_force sqrt(h / max |a_i|), C_visc h^2 rho / mu).
///
/// Walls: planes carried by fixed wall particles (several layers, Adami, Hu & Adams 2012,
/// doi:10.1016/j.jcp.2012.05.005): each step they take the Shepard-weighted stress of their
/// soil neighbours corrected by the hydrostatic term, sigma_w = (sum sigma_s W - I g . sum
/// rho_s (x_w - x_s) W) / sum W, and a mirrored velocity (no-slip: -v~; free-slip: the normal
/// part mirrored). On top, a hard guard moves any soil particle that ends a drift behind a
/// wall plane back onto it and removes its inward normal velocity; such corrections are counted.

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <vector>

#include "runout/material/constitutive_model.hpp"
#include "runout/sph/cell_list.hpp"
#include "runout/sph/particles.hpp"
#include "runout/sph/step_scratch.hpp"
#include "runout/sph/terrain_contact.hpp"

namespace runout::sph {

/// A rigid plane. Soil stays on the side `normal` points to.
struct PlaneWall {
  Vec3 point{};
  Vec3 normal{0, 0, 1};  ///< unit normal into the soil
  bool free_slip = true;
};

/// Kernel choice.
enum class KernelType { wendland_c2, cubic_spline };

struct SolverSettings {
  double smoothing_length = 0.0;   ///< h [m] (required)
  KernelType kernel = KernelType::wendland_c2;
  /// C_cfl. 0.4: the hard-terrain suite stays leak- and NaN-free up to 1.0 and within its energy
  /// bound up to 0.5 (0.045 of m g H at 0.6), and the validation figures move by less than their
  /// tolerances' tenth from 0.2 (docs/sph.md, "Time step").
  double cfl = 0.4;
  double force_factor = 0.25;      ///< C_force
  double viscous_factor = 0.125;   ///< C_visc
  double viscosity = 0.0;          ///< largest dynamic viscosity of any model [Pa s], for the viscous limit
  double artificial_viscosity_alpha = 0.1;
  double artificial_viscosity_beta = 0.0;
  Vec3 gravity{0.0, 0.0, -9.81};   ///< [m/s^2]
  double damping = 0.0;            ///< xi [1/s]; > 0 for dynamic relaxation
  /// delta of the density diffusion term for weakly compressible fluids (Molteni & Colagrossi
  /// 2009, doi:10.1016/j.cpc.2008.12.004, with the hydrostatic correction of Fourtakas et al.
  /// 2019, doi:10.1016/j.compfluid.2019.06.009); 0 = off (soil), 0.1 usual for water.
  double density_diffusion = 0.0;
  /// epsilon of the artificial stress against the tensile instability (Gray, Monaghan & Swift
  /// 2001): each particle gets R = Q diag(r_a) Q^T with r_a = -epsilon sigma_a / rho^2 for
  /// tensile principal stresses sigma_a (0 otherwise), and each pair adds f^n (R_i + R_j) to
  /// its stress term, f = W(r_ij) / W(particle_spacing). 0 = off; 0.3 with n = 4 is usual.
  double artificial_stress = 0.0;
  double artificial_stress_exponent = 4.0;  ///< n
  double particle_spacing = 0.0;            ///< dx [m], needed by the artificial stress
  /// Multiply L_i by the inverse of its kernel moment matrix sum_j V_j (x_j - x_i) (x) grad_i W_ij
  /// (Bonet & Lok 1999, doi:10.1016/S0045-7825(99)00051-1), making the velocity gradient exact
  /// for linear fields also where the kernel is truncated (free surfaces), B = M^-T applied to
  /// each kernel gradient. Momentum then takes the form the corrected gradient implies for
  /// energy, a_i = (1 / rho_i) sum_j V_j (sigma_i B_i + sigma_j B_j) grad_i W_ij: the internal
  /// forces do exactly the work sum_i V_i sigma_i : L_i the stresses take up, and the pair
  /// terms stay antisymmetric, so momentum is kept too. Particles within the terrain's reach
  /// keep B = I (the contact's normal push and friction law act there, docs/sph.md).
  /// Continuity then takes the corrected divergence, d rho_i / dt = -rho_i tr(L_i B_i), so
  /// that density and stress see the same volumetric strain rate (exact for linear fields).
  /// On by default; the hydrostatic column is validated with it off (docs/sph.md).
  bool velocity_gradient_correction = true;
  /// Extra search radius / h. The lists are rebuilt once a particle has moved the skin from
  /// where it was at the build, or half of it from the middle of all the displacements (the
  /// bound on how far two particles can have closed; Solver::update_neighbours).
  double neighbour_skin = 0.2;
  double max_dt = 1e30;            ///< [s]
  /// Bounds of a soil particle's density as multiples of its model's reference density. A
  /// particle whose neighbours spread apart (a free surface, a tension-cut granular mass
  /// breaking up) would otherwise thin without bound: its volume m / rho and its wave speed grow
  /// until it dominates its neighbours' sums and collapses the time step (found on real
  /// terrain and on a spike, docs/sph.md). Physical density changes of the solid models are
  /// a few percent; the dilatancy model's expansion (air entering) stays well inside.
  double density_floor_ratio = 0.5;
  double density_ceiling_ratio = 2.0;
  /// A floor per material index where given (NaN or a missing entry: density_floor_ratio). A
  /// dense soil that dilates, or a dry granular mass, may need a floor nearer 1 than a loose
  /// saturated one (docs/sph.md, "Density bounds").
  std::vector<double> material_density_floor_ratio;
  /// Keep a copy of the state every this many steps (0: none), so that a step leaving a
  /// non-finite value in a soil particle is reported (NonFiniteState) with the solver put back
  /// at the last copy, a good state at most this many steps earlier, for a checkpoint. A copy
  /// costs about 5% of a step and ~290 bytes per particle (docs/benchmarks.md); every 10th
  /// step, 0.5%.
  unsigned last_good_state_interval = 10;
};

/// Wall-clock seconds spent in each phase of the steps so far.
struct SolverTimings {
  double neighbour_search = 0.0;   ///< cell binning, reordering, neighbour lists
  double deformation = 0.0;        ///< velocity gradient and density rate (pair loop)
  double constitutive = 0.0;       ///< the constitutive update
  double walls = 0.0;              ///< wall-particle extrapolation
  double momentum = 0.0;           ///< accelerations (pair loop)
  double integration = 0.0;        ///< kicks, drift, plane-wall guard, status
  /// terrain guard, basal friction and push smoothing (the terrain pairs inside the pair loops
  /// and the terrain normals of wall extrapolation are counted under momentum and walls)
  double contact = 0.0;
};

/// Figures of the current state.
struct SolverStatus {
  double time = 0.0;
  double dt = 0.0;
  std::uint64_t steps = 0;
  std::uint64_t neighbour_rebuilds = 0;
  std::uint64_t wall_corrections = 0;   ///< particles put back in front of a wall (want 0)
  std::uint64_t terrain_corrections = 0;  ///< particles the guard put back onto the terrain
  /// The guard's corrections by how deep below the terrain's plane the particle was, in units
  /// of the particle spacing dx (SolverSettings::particle_spacing, or h where it is 0), with
  /// the bounds kTerrainDepthBounds: [0, 1e-3), [1e-3, 1e-2), [1e-2, 0.1), [0.1, 0.5), >= 0.5.
  /// The first bin is round-off; the others are particles the wall layers let through.
  std::array<std::uint64_t, 5> terrain_correction_depths{};
  std::uint64_t terrain_violations = 0;   ///< particles left below the terrain after the guard (must be 0)
  std::uint64_t off_terrain = 0;          ///< soil particles found beyond the terrain's kept triangles (each left the run there)
  std::uint64_t departed = 0;             ///< soil particles that left the domain (frozen there)
  std::uint64_t density_limited = 0;      ///< particle-steps whose density was held at a bound (SolverSettings)
  /// Terrain wall particles made near the soil at the last list build, and the most held at
  /// once (TerrainContact's walls near the soil; 0 when the caller made them all up front).
  std::uint64_t terrain_wall_particles = 0;
  std::uint64_t peak_terrain_wall_particles = 0;
  double kinetic_energy = 0.0;           ///< sum 1/2 m |v|^2 of soil [J]
  double max_speed = 0.0;                ///< [m/s]
  double mean_neighbours = 0.0;          ///< list entries per soil particle (soil and wall neighbours within 2h + skin)
  SolverTimings timings;
};

/// Everything a run needs to continue bit-identically (with the same thread count): the
/// particles in their current order, the status, where the particles were when the
/// neighbour lists were last built (the lists are rebuilt from those positions on restore),
/// and the terrain's smoothed normal push per particle, which the first half kick of the next
/// step applies friction with (without it a resumed run over terrain took one frictionless
/// half step and parted from the uninterrupted one).
struct SolverState {
  Particles particles;
  SolverStatus status;
  std::vector<Vec3> positions_at_build;
  std::vector<double> basal_push;  ///< [m/s^2] per particle, 0 away from the terrain
  bool started = false;
};

/// Thrown by Solver::step when the step left a NaN or an infinity in a soil particle's
/// position, velocity, density, pore pressure or stress. With
/// SolverSettings::last_good_state_interval the solver is back at its last good copy.
class NonFiniteState : public std::runtime_error {
 public:
  NonFiniteState(std::uint32_t particle_id, std::string field, double step_start_s, bool rolled_back);
  std::uint32_t particle_id;  ///< Particles::id of the first particle found
  std::string field;          ///< "position", "velocity", "density", "pore_pressure" or "stress"
  double step_start_s;        ///< [s] the time the failed step started from
  bool rolled_back;           ///< whether the solver is back at its last good copy (status().time)
};

class Solver {
 public:
  /// \param[in] models one per material index used by the soil particles (not owned).
  /// \param[in] terrain the rigid terrain, with basal friction on the soil particles within one
  /// particle spacing of it (docs/sph.md, "Terrain contact"). Its wall particles (wall index
  /// kTerrainWall) take the normal part of the extrapolated stress only, so that the basal
  /// shear is the friction law's alone.
  /// \throws std::invalid_argument for a missing smoothing length, a material index without
  /// a model, a non-unit wall normal, or a terrain without the particle spacing.
  Solver(Particles particles, std::vector<const material::ConstitutiveModel*> models, std::vector<PlaneWall> walls,
         SolverSettings settings, std::optional<TerrainContact> terrain = std::nullopt);

  /// Advances one adaptive step; returns dt [s].
  /// \throws NonFiniteState if the step left a non-finite value in a soil particle.
  double step();
  /// Steps until `time` (the last step shortened to land on it).
  void advance_to(double time);
  /// Whether the run has reached `time` (to a relative 1e-12).
  bool reached(double time) const { return status_.time >= time * (1.0 - 1e-12); }
  /// One step, shortened if needed so that it does not pass `time`; returns its dt [s].
  double step_towards(double time);

  const Particles& particles() const { return particles_; }
  Particles& particles() { return particles_; }
  const SolverStatus& status() const { return status_; }
  /// The lowest density a soil particle of material index `material` may reach [kg/m^3].
  double density_floor(std::size_t material) const { return density_floor_.at(material); }
  /// Soil particles whose density is now held at their material's floor, per material index.
  std::vector<std::size_t> particles_at_density_floor() const;
  SolverSettings& settings() { return settings_; }
  /// The next step's dt from the current state [s].
  double stable_dt() const;
  /// Which limit sets stable_dt() and the particle that sets it, for a diagnosis.
  struct TimeStepLimit {
    const char* limit = "none";  ///< "sound and flow speed", "acceleration", "viscosity" or "none"
    std::size_t particle = 0;    ///< index into particles()
    double dt = 0.0;             ///< [s]
  };
  TimeStepLimit time_step_limit() const;
  /// The limit that set the last step's dt (before any clamp to a target time).
  const TimeStepLimit& last_time_step_limit() const { return last_limit_; }

  /// Soil leaving `domain` is frozen there as ParticleKind::departed: what leaves the scene
  /// costs nothing and cannot fall for ever.
  void set_domain(const Box3& domain) { domain_ = domain; has_domain_ = true; }

  /// A copy of the state for a checkpoint.
  SolverState state() const;
  /// The same copy into `out`, reusing its arrays' memory.
  void copy_state(SolverState& out) const;
  /// Continues from a checkpointed state (same models, walls and settings as the run that
  /// wrote it). \throws std::invalid_argument if the arrays do not fit together.
  void restore(SolverState state);

 private:
  /// The step itself, without the check for non-finite values: its phases in the order of
  /// the header's integrator, each timed (SolverTimings).
  double advance_one_step();
  class PhaseClock;
  /// Before the first step: lists, sound speeds, walls, rates, accelerations of the initial state.
  template <typename TKernel> void evaluate_initial_state(PhaseClock& clock);
  /// v += dt a for the soil (a half kick with dt / 2).
  void kick(double dt);
  /// x += dt v for the soil.
  void drift(double dt);
  /// Soil beyond the domain becomes ParticleKind::departed, frozen where it left.
  void freeze_departed();
  /// rho += dt d rho / dt, held within the density bounds (counted in status().density_limited).
  void advance_density(double dt);
  /// The terrain's friction over dt, on the smoothed push (TerrainContact).
  void apply_basal_friction(double dt);
  /// The terrain push's Shepard average for the next friction (TerrainContact).
  template <typename TKernel> void smooth_terrain_push();
  template <typename TKernel> void rates_of_deformation();
  template <typename TKernel> void extrapolate_walls();
  template <typename TKernel> void accelerations();
  void update_neighbours(bool force);
  void remake_terrain_walls(double radius);
  void constitutive_update(double dt);
  void enforce_walls();
  void enforce_terrain();
  void update_status();
  void compute_artificial_stress();
  /// The momentum pass's per-particle weights (1 / rho^2, or 1 / rho corrected) and the stress
  /// its pairs use (sigma, or sigma B corrected, formed in B's buffer); returns that stress.
  const std::vector<material::Matrix3>& momentum_weights();
  void refresh_sound_speeds();

  Particles particles_;
  std::vector<const material::ConstitutiveModel*> models_;
  std::vector<PlaneWall> walls_;
  SolverSettings settings_;
  SolverStatus status_;
  CellList cells_;
  NeighbourLists neighbours_;
  /// Wall particles with a soil particle in their list; the others are out of every soil
  /// particle's reach until the next rebuild (the skin), so their extrapolation is skipped.
  std::vector<std::uint32_t> active_walls_;
  /// The terrain's unit normal over each terrain wall particle, by particle index (empty
  /// without terrain; {0, 0, 1} off the terrain and for soil and plane walls): the direction
  /// that wall pushes along.
  std::vector<Vec3> wall_normals_;
  std::vector<std::uint8_t> wall_flags_;
  const std::vector<std::uint8_t>& wall_flags();
  TimeStepLimit last_limit_;
  SolverState last_good_;  ///< the last good copy (SolverSettings::last_good_state_interval)
  void find_active_walls();
  std::vector<Vec3> positions_at_build_;
  std::vector<double> density_floor_;  ///< [kg/m^3] per material index (SolverSettings::material_density_floor_ratio)
  StepScratch scratch_;
  std::optional<TerrainContact> terrain_;
  Box3 domain_;
  bool has_domain_ = false;
  bool started_ = false;
};

}  // namespace runout::sph
