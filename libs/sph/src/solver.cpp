#include "runout/sph/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "runout/sph/kernels.hpp"

namespace runout::sph {

using material::Matrix3;

namespace {

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Particles per OpenMP work item of the per-particle loops. Dynamic scheduling, because soil
/// and wall particles (which most loops skip) lie in blocks of the cell order and a static
/// split left one core with most of the soil (1.46x on 2 threads instead of ~2x). Results do
/// not depend on the schedule: each particle sums over its own list in a fixed order and
/// writes only its own entries.
constexpr int kChunk = 256;

/// Below this det M a particle has too few neighbours for a 3D moment matrix and keeps B = I.
constexpr double kMinimumMomentDeterminant = 1e-3;

}  // namespace

Solver::Solver(Particles particles, std::vector<const material::ConstitutiveModel*> models, std::vector<PlaneWall> walls,
               SolverSettings settings, std::optional<TerrainContact> terrain)
    : particles_(std::move(particles)), models_(std::move(models)), walls_(std::move(walls)), settings_(settings), terrain_(std::move(terrain)) {
  if (!(settings_.smoothing_length > 0)) throw std::invalid_argument("sph solver: smoothing length must be positive");
  if (terrain_ && !(settings_.particle_spacing > 0)) throw std::invalid_argument("sph solver: terrain contact needs the particle spacing");
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (particles_.kind[i] == ParticleKind::soil && (particles_.material[i] >= models_.size() || models_[particles_.material[i]] == nullptr))
      throw std::invalid_argument("sph solver: particle " + std::to_string(i) + " has no constitutive model");
  for (const auto& wall : walls_)
    if (std::abs(dot(wall.normal, wall.normal) - 1.0) > 1e-9) throw std::invalid_argument("sph solver: wall normal must be a unit vector");
  if (!(settings_.density_floor_ratio > 0 && settings_.density_floor_ratio <= 1 && settings_.density_ceiling_ratio >= 1))
    throw std::invalid_argument("sph solver: density bounds must bracket the reference density");
  density_floor_.assign(models_.size(), 0.0);
  for (std::size_t k = 0; k < models_.size(); ++k) {
    double ratio = settings_.density_floor_ratio;
    if (k < settings_.material_density_floor_ratio.size() && !std::isnan(settings_.material_density_floor_ratio[k]))
      ratio = settings_.material_density_floor_ratio[k];
    if (!(ratio > 0 && ratio <= 1)) throw std::invalid_argument("sph solver: a material's density floor must be in (0, 1]");
    if (models_[k] != nullptr) density_floor_[k] = ratio * models_[k]->reference_density();
  }
  sound_speed_.assign(particles_.size(), 0.0);
  if (settings_.artificial_stress > 0 && !(settings_.particle_spacing > 0))
    throw std::invalid_argument("sph solver: the artificial stress needs the particle spacing");
}

std::vector<std::size_t> Solver::particles_at_density_floor() const {
  const auto& p = particles_;
  std::vector<std::size_t> count(density_floor_.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == ParticleKind::soil && p.density[i] <= density_floor_[p.material[i]]) ++count[p.material[i]];
  return count;
}

void Solver::compute_artificial_stress() {
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  artificial_stress_.resize(particles_.size());
  const double epsilon = settings_.artificial_stress;
  auto& p = particles_;
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) {
      artificial_stress_[i].setZero();
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Matrix3> principal(p.stress[i]);
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      if (principal.eigenvalues()(a) > 0.0) r(a) = -epsilon * principal.eigenvalues()(a) / (p.density[i] * p.density[i]);
    artificial_stress_[i] = principal.eigenvectors() * r.asDiagonal() * principal.eigenvectors().transpose();
  }
}

void Solver::update_neighbours(bool force) {
  const double h = settings_.smoothing_length;
  const double radius = (2.0 + settings_.neighbour_skin) * h;
  // The wall flags of the last build still hold: walls are made and dropped only at builds.
  if (!force && lists_still_complete(particles_.position, positions_at_build_, wall_flags_, settings_.neighbour_skin * h)) return;
  if (terrain_ && terrain_->makes_walls()) remake_terrain_walls(radius);
  // Reorder by cell for memory locality, then list neighbours on the reordered arrays.
  cells_.build(particles_.position, radius);
  const std::vector<std::uint32_t> order = cells_.cell_order();
  particles_.permute(order);
  std::vector<double> speeds(sound_speed_.size());
  for (std::size_t i = 0; i < order.size(); ++i) speeds[i] = sound_speed_[order[i]];
  sound_speed_.swap(speeds);
  cells_.build(particles_.position, radius);
  cells_.neighbour_lists(particles_.position, radius, neighbours_, &wall_flags());
  find_active_walls();
  positions_at_build_ = particles_.position;
  ++status_.neighbour_rebuilds;
}

void Solver::remake_terrain_walls(double radius) {
  std::vector<std::uint32_t> kept;
  const std::uint64_t added = terrain_->remake_walls(particles_, radius, kept);
  if (!kept.empty()) {
    std::vector<double> speeds(kept.size());
    for (std::size_t i = 0; i < kept.size(); ++i) speeds[i] = sound_speed_[kept[i]];
    sound_speed_.swap(speeds);
  }
  sound_speed_.resize(particles_.size(), 0.0);
  status_.terrain_wall_particles = added;
  status_.peak_terrain_wall_particles = std::max(status_.peak_terrain_wall_particles, added);
}

const std::vector<std::uint8_t>& Solver::wall_flags() {
  // Wall particles need only their soil neighbours (the extrapolation reads nothing else).
  wall_flags_.resize(particles_.size());
  for (std::size_t i = 0; i < particles_.size(); ++i) wall_flags_[i] = particles_.kind[i] == ParticleKind::wall ? 1 : 0;
  return wall_flags_;
}

void Solver::find_active_walls() {
  auto& p = particles_;
  active_walls_.clear();
  active_wall_normals_.clear();
  for (std::size_t w = 0; w < p.size(); ++w) {
    if (p.kind[w] != ParticleKind::wall) continue;
    bool reached = false;
    for (std::uint32_t k = neighbours_.start[w]; k < neighbours_.start[w + 1] && !reached; ++k)
      reached = p.kind[neighbours_.neighbours[k]] == ParticleKind::soil;
    if (reached) {
      active_walls_.push_back(static_cast<std::uint32_t>(w));
      // Wall particles do not move: the terrain's normal over one is looked up once per list
      // build, not twice per step (the lookups were over a quarter of the walls' time on terrain).
      Vec3 normal = {0, 0, 1};
      TerrainSurface::Sample surface;
      if (p.wall[w] == kTerrainWall && terrain_ && terrain_->surface().sample(p.position[w][0], p.position[w][1], surface))
        normal = surface.normal;
      active_wall_normals_.push_back(normal);
    } else {
      // What extrapolate_walls would give it: no soil within the kernel's support.
      p.stress[w] = Matrix3::Zero();
      p.velocity[w] = {0, 0, 0};
    }
  }
}

template <typename TKernel>
void Solver::rates_of_deformation() {
  const double h = settings_.smoothing_length;
  const double support_squared = integer_power<2>(TKernel::kSupport * h);
  const double inverse_h = 1.0 / h;
  const double gradient_scale = 1.0 / integer_power<TKernel::kDimension + 2>(h);
  const double diffusion = settings_.density_diffusion;
  const bool correct = settings_.velocity_gradient_correction;
  const Vec3& g = settings_.gravity;
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  auto& p = particles_;
  volume_.resize(particles_.size());
  pair_factor_.resize(neighbours_.neighbours.size());
  if (correct) gradient_correction_.assign(particles_.size(), Matrix3::Identity());
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) volume_[i] = p.mass[i] / p.density[i];
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    // Accumulated as plain doubles: Eigen temporaries per pair cost more than the arithmetic.
    double gradient[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    // M = sum_j V_j (x_j - x_i) (x) grad_i W_ij = -sum_j V_j (dW/dr / r) x_ij (x) x_ij is
    // symmetric: six sums, not nine (fewer accumulators than registers).
    double moment[6] = {0, 0, 0, 0, 0, 0};  // xx, xy, xz, yy, yz, zz
    double density_rate = 0.0;  // [kg/m^3/s], the density diffusion
    const Vec3& xi = p.position[i];
    const Vec3& vi = p.velocity[i];
    bool touches_terrain = false;
    for (std::uint32_t k = neighbours_.start[i]; k < neighbours_.start[i + 1]; ++k) {
      const std::uint32_t j = neighbours_.neighbours[k];
      const Vec3 rij = {xi[0] - p.position[j][0], xi[1] - p.position[j][1], xi[2] - p.position[j][2]};
      const double r2 = dot(rij, rij);
      if (r2 >= support_squared || r2 == 0.0) {
        pair_factor_[k] = 0.0f;
        continue;
      }
      touches_terrain = touches_terrain || (correct && p.wall[j] == kTerrainWall);
      // sqrt and the division run side by side: 1/q = h r / r^2.
      const double r = std::sqrt(r2);
      const double inverse_r2 = 1.0 / r2;
      const double factor = TKernel::gradient_factor(r * inverse_h, h * r * inverse_r2) * gradient_scale;
      pair_factor_[k] = static_cast<float>(factor);
      const Vec3 vji = {p.velocity[j][0] - vi[0], p.velocity[j][1] - vi[1], p.velocity[j][2] - vi[2]};
      const double volume = volume_[j];
      const double weight = volume * factor;  // V_j grad_i W_ij = weight x_ij
      if (diffusion > 0.0 && p.kind[j] == ParticleKind::soil) {
        // 2 delta h c sum_j V_j ((rho_i - rho_j) - (rho_i - rho_j)_hydrostatic) (x_ij . grad_i W) / |x_ij|^2,
        // the hydrostatic difference rho0 g . x_ij / c^2 of a column at rest taken out.
        const double c = sound_speed_[i];
        const double hydrostatic = p.density[i] * dot(g, rij) / (c * c);
        density_rate += 2.0 * diffusion * h * c * ((p.density[i] - p.density[j]) - hydrostatic) * weight * r2 / (r2 + 0.01 * h * h);
      }
      for (int a = 0; a < 3; ++a) {
        const double weighted = weight * vji[a];
        for (int b = 0; b < 3; ++b) gradient[a][b] += weighted * rij[b];
      }
      if (correct) {
        const double wx = weight * rij[0], wy = weight * rij[1], wz = weight * rij[2];
        moment[0] -= wx * rij[0];
        moment[1] -= wx * rij[1];
        moment[2] -= wx * rij[2];
        moment[3] -= wy * rij[1];
        moment[4] -= wy * rij[2];
        moment[5] -= wz * rij[2];
      }
    }
    Matrix3 velocity_gradient;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) velocity_gradient(a, b) = gradient[a][b];
    // -div v = sum_j V_j (v_i - v_j) . grad_i W_ij = -tr(L) [1/s]: the trace of the sum, not a
    // second sum per pair.
    double compression = -(gradient[0][0] + gradient[1][1] + gradient[2][2]);
    if (correct && !touches_terrain) {
      // L B with B = M^-1; a particle with too few neighbours for an invertible M keeps L, and
      // so does one in the terrain's reach: there the contact's own treatment acts (normal
      // push of the staircase of wall particles, friction law), validated with B = I, and
      // any choice of B_i stays energy-consistent as long as momentum uses the same one.
      Matrix3 m;
      m << moment[0], moment[1], moment[2], moment[1], moment[3], moment[4], moment[2], moment[4], moment[5];
      if (m.determinant() > kMinimumMomentDeterminant) {  // else B stays I
        const Matrix3 inverse = m.inverse();
        velocity_gradient = velocity_gradient * inverse;
        gradient_correction_[i] = inverse.transpose();
        // The density follows the corrected divergence too, -rho tr(L B): the volumetric strain
        // eps_v = rho0 / rho - 1 that the dilatancy model reads (docs/model.md) is then the one the
        // stress took up. The plain sum was short by up to 72% at a free surface
        // (tests/sph/linear_field_test.cpp), and at Shenzhen (m0 = 0.64, dx = 20 m) gave eps_v
        // of -4% where the stress had seen -0.1%, so m_s passed m_crit and the fill dilated.
        compression = -velocity_gradient.trace();
      }
    }
    p.velocity_gradient[i] = velocity_gradient;
    p.density_rate[i] = p.density[i] * compression + density_rate;
  }
}

template <typename TKernel>
void Solver::extrapolate_walls() {
  const double h = settings_.smoothing_length;
  const double support = TKernel::kSupport * h;
  const Vec3& g = settings_.gravity;
  const auto count = static_cast<std::ptrdiff_t>(active_walls_.size());
  auto& p = particles_;
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t a = 0; a < count; ++a) {
    const std::uint32_t w = active_walls_[a];
    double weight = 0.0, density = 0.0, hydrostatic = 0.0;
    Matrix3 stress = Matrix3::Zero();
    Vec3 velocity = {0, 0, 0};
    const Vec3& xw = p.position[w];
    for (std::uint32_t k = neighbours_.start[w]; k < neighbours_.start[w + 1]; ++k) {
      const std::uint32_t s = neighbours_.neighbours[k];
      if (p.kind[s] != ParticleKind::soil) continue;
      const Vec3 rws = {xw[0] - p.position[s][0], xw[1] - p.position[s][1], xw[2] - p.position[s][2]};
      const double r = std::sqrt(dot(rws, rws));
      if (r >= support) continue;
      const double W = TKernel::value(r, h);
      weight += W;
      stress += W * p.stress[s];
      density += W * p.density[s];
      hydrostatic += W * p.density[s] * dot(g, rws);
      for (int d = 0; d < 3; ++d) velocity[d] += W * p.velocity[s][d];
    }
    if (weight <= 0.0) {
      p.stress[w] = Matrix3::Zero();
      p.velocity[w] = {0, 0, 0};
      continue;
    }
    // Adami et al. (2012), Eq. 27 generalised to the stress tensor (stationary wall).
    p.stress[w] = (stress - hydrostatic * Matrix3::Identity()) / weight;
    p.density[w] = density / weight;
    for (int d = 0; d < 3; ++d) velocity[d] /= weight;
    if (p.wall[w] == kTerrainWall) {
      // Terrain: only the normal stress, as an isotropic stress, so the wall pushes along its
      // normal and the basal shear is the friction law's alone; free-slip velocity mirror.
      const Vec3& n = active_wall_normals_[a];
      const Eigen::Vector3d normal(n[0], n[1], n[2]);
      const double normal_stress = normal.dot(p.stress[w] * normal);
      p.stress[w] = normal_stress * Matrix3::Identity();
      const double along = dot(velocity, n);
      for (int d = 0; d < 3; ++d) p.velocity[w][d] = velocity[d] - 2.0 * along * n[d];
      continue;
    }
    const PlaneWall& plane = walls_[p.wall[w]];
    if (plane.free_slip) {
      const double normal = dot(velocity, plane.normal);
      for (int d = 0; d < 3; ++d) p.velocity[w][d] = velocity[d] - 2.0 * normal * plane.normal[d];
    } else {
      for (int d = 0; d < 3; ++d) p.velocity[w][d] = -velocity[d];
    }
  }
}

template <typename TKernel>
void Solver::accelerations() {
  const double h = settings_.smoothing_length;
  const double alpha = settings_.artificial_viscosity_alpha, beta = settings_.artificial_viscosity_beta;
  const Vec3& g = settings_.gravity;
  const double damping = settings_.damping;
  const bool with_artificial_stress = settings_.artificial_stress > 0.0;
  if (with_artificial_stress) compute_artificial_stress();
  const double reference_kernel = with_artificial_stress ? TKernel::value(settings_.particle_spacing, h) : 1.0;
  const double exponent = settings_.artificial_stress_exponent;
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  auto& p = particles_;
  // The density weights per particle once, not per pair (a 3 x 3 divided by a scalar is nine divisions).
  density_weight_.resize(particles_.size());
  if (terrain_) terrain_->resize(particles_.size());
  // The corrected gradient's momentum form (see SolverSettings::velocity_gradient_correction):
  // a_i = (1 / rho_i) sum_j V_j (sigma_i B_i + sigma_j B_j) grad_i W_ij, B = M^-T. The loop
  // below is written for sum_j m_j w_j S_j grad W with S = sigma, w = 1 / rho^2; the corrected
  // form is the same loop with S = sigma B and w = 1 / (rho_i rho_j), the 1 / rho_i applied
  // per particle.
  const bool correct = settings_.velocity_gradient_correction;
  // B is needed no more once sigma B is formed: the same buffer holds it (72 B per particle less).
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    density_weight_[i] = correct ? 1.0 / p.density[i] : 1.0 / (p.density[i] * p.density[i]);
    if (correct) gradient_correction_[i] = p.kind[i] == ParticleKind::soil ? Matrix3(p.stress[i] * gradient_correction_[i]) : p.stress[i];
  }
  const std::vector<Matrix3>& force_stress = correct ? gradient_correction_ : p.stress;
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const Vec3& xi = p.position[i];
    const Vec3& vi = p.velocity[i];
    // sum_j m_j (sigma_i / rho_i^2) grad W = (sigma_i / rho_i^2) sum_j m_j grad W: the own
    // stress multiplies once, after the loop.
    double a[3] = {0, 0, 0};
    double weighted_gradient[3] = {0, 0, 0};
    // Pairs with terrain wall particles: the own-stress term takes only the normal stress,
    // sigma_nn I, so that the terrain pushes along its normal and resists no shear (the
    // friction law does that); with sigma_i the wall pairs would return about half the
    // particle's shear stress as a no-slip-like traction.
    double terrain_gradient[3] = {0, 0, 0};
    double terrain_force[3] = {0, 0, 0};  // the terrain pairs' other terms; only their normal part acts
    const double own_scale = correct ? density_weight_[i] : 1.0;  // 1 / rho_i or 1
    for (std::uint32_t k = neighbours_.start[i]; k < neighbours_.start[i + 1]; ++k) {
      const std::uint32_t j = neighbours_.neighbours[k];
      // The kernel gradient factor of this pair from the deformation pass (same positions);
      // 0 beyond the support.
      const double cached = pair_factor_[k];
      if (cached == 0.0) continue;
      const Vec3 rij = {xi[0] - p.position[j][0], xi[1] - p.position[j][1], xi[2] - p.position[j][2]};
      const double r2 = dot(rij, rij);
      const double mj = p.mass[j];
      const double factor = mj * cached;
      const Vec3 grad = {factor * rij[0], factor * rij[1], factor * rij[2]};  // m_j grad_i W_ij
      const bool terrain_pair = terrain_.has_value() && p.wall[j] == kTerrainWall && p.kind[j] == ParticleKind::wall;
      double* sum = terrain_pair ? terrain_force : a;
      // The own-stress term's gradient sum: m_j grad W (plain), V_j grad W (corrected).
      double* gradient_sum = terrain_pair ? terrain_gradient : weighted_gradient;
      const double gradient_weight = correct ? density_weight_[j] : 1.0;
      for (int d = 0; d < 3; ++d) gradient_sum[d] += gradient_weight * grad[d];
      const Matrix3& sj = force_stress[j];
      const double wj = own_scale * density_weight_[j];
      for (int d = 0; d < 3; ++d) sum[d] += wj * (sj(d, 0) * grad[0] + sj(d, 1) * grad[1] + sj(d, 2) * grad[2]);
      if (with_artificial_stress && p.kind[j] == ParticleKind::soil) {
        const Matrix3 term =
            std::pow(TKernel::value(std::sqrt(r2), h) / reference_kernel, exponent) * (artificial_stress_[i] + artificial_stress_[j]);
        for (int d = 0; d < 3; ++d) a[d] += term(d, 0) * grad[0] + term(d, 1) * grad[1] + term(d, 2) * grad[2];
      }
      const Vec3 vij = {vi[0] - p.velocity[j][0], vi[1] - p.velocity[j][1], vi[2] - p.velocity[j][2]};
      const double approach = dot(vij, rij);
      // Approaching pairs only: (-alpha c mu + beta mu^2) / rho_mean with mu = h v.x / (r^2 +
      // 0.01 h^2), over one division. Computed for every pair and kept or dropped without a
      // branch: half the pairs approach, unpredictably, and the mispredictions cost more.
      const double distance_term = r2 + 0.01 * h * h;
      const double speed = p.kind[j] == ParticleKind::soil ? 0.5 * (sound_speed_[i] + sound_speed_[j]) : sound_speed_[i];
      const double hv = h * approach;
      const double viscous = static_cast<double>(approach < 0.0) * 2.0 * hv * (-alpha * speed * distance_term + beta * hv) /
                             (distance_term * distance_term * (p.density[i] + p.density[j]));
      for (int d = 0; d < 3; ++d) sum[d] -= viscous * grad[d];
    }
    const Matrix3& si = force_stress[i];
    const double wi = density_weight_[i];
    if (terrain_gradient[0] != 0.0 || terrain_gradient[1] != 0.0 || terrain_gradient[2] != 0.0) {
      // The terrain's push: the normal part of its pairs' force. (Wall particles on the
      // axis-aligned lattice under a slope form a staircase whose gradient sum leans along
      // the slope; left in, that lean acts as a spurious basal shear.)
      TerrainSurface::Sample surface;
      if (!terrain_->surface().sample(xi[0], xi[1], surface)) surface.normal = {0, 0, 1};
      const Vec3& n = surface.normal;
      const Eigen::Vector3d normal(n[0], n[1], n[2]);
      // (A particle with terrain pairs keeps B = I, so the corrected form differs here only in
      // its weights V_j / rho_i.)
      const double normal_stress = normal.dot(si * normal);
      double push = 0.0;
      for (int d = 0; d < 3; ++d) push += (terrain_force[d] + wi * normal_stress * terrain_gradient[d]) * n[d];
      for (int d = 0; d < 3; ++d) a[d] += push * n[d];
      terrain_->record_push(static_cast<std::size_t>(i), push);
    } else if (terrain_) {
      terrain_->record_no_contact(static_cast<std::size_t>(i));
    }
    Vec3 total;
    for (int d = 0; d < 3; ++d)
      total[d] = g[d] - damping * vi[d] + a[d] +
                 wi * (si(d, 0) * weighted_gradient[0] + si(d, 1) * weighted_gradient[1] + si(d, 2) * weighted_gradient[2]);
    p.acceleration[i] = total;
  }
}

SolverState Solver::state() const {
  SolverState copy;
  copy_state(copy);
  return copy;
}

void Solver::copy_state(SolverState& out) const {
  out.particles = particles_;
  out.status = status_;
  out.positions_at_build = positions_at_build_;
  out.basal_push = terrain_ ? terrain_->smoothed_push() : std::vector<double>();
  out.basal_push.resize(particles_.size(), 0.0);  // empty before the first step or without terrain
  out.started = started_;
}

NonFiniteState::NonFiniteState(std::uint32_t particle_id_, std::string field_, double step_start_s_, bool rolled_back_)
    : std::runtime_error("sph solver: the step from t = " + std::to_string(step_start_s_) + " s left a non-finite " + field_ +
                         " in particle " + std::to_string(particle_id_)),
      particle_id(particle_id_),
      field(std::move(field_)),
      step_start_s(step_start_s_),
      rolled_back(rolled_back_) {}

namespace {

/// Where a step left a non-finite value: the field that a step computes first among those
/// holding one (drift, continuity, the constitutive update, then the kick, so the field
/// named is the origin, not the neighbours' velocities it spread to), and the first soil
/// particle (by index) holding it there.
std::optional<std::pair<std::size_t, const char*>> first_non_finite_soil(const Particles& p) {
  const auto count = static_cast<std::ptrdiff_t>(p.size());
  const auto finite3 = [](const Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); };
  const auto first_where = [&](auto&& finite) {
    std::ptrdiff_t first = count;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (std::ptrdiff_t i = 0; i < count; ++i)
      if (p.kind[i] == ParticleKind::soil && i < first && !finite(static_cast<std::size_t>(i))) first = i;
    return first;
  };
  // One pass over every field first: it is all a healthy step costs.
  if (first_where([&](std::size_t i) {
        return finite3(p.position[i]) && std::isfinite(p.density[i]) && std::isfinite(p.pore_pressure[i]) && p.stress[i].allFinite() &&
               finite3(p.velocity[i]);
      }) == count)
    return std::nullopt;
  const std::pair<const char*, std::function<bool(std::size_t)>> fields[] = {
      {"position", [&](std::size_t i) { return finite3(p.position[i]); }},
      {"density", [&](std::size_t i) { return std::isfinite(p.density[i]); }},
      {"stress", [&](std::size_t i) { return p.stress[i].allFinite(); }},
      {"pore_pressure", [&](std::size_t i) { return std::isfinite(p.pore_pressure[i]); }},
      {"velocity", [&](std::size_t i) { return finite3(p.velocity[i]); }}};
  for (const auto& [name, finite] : fields)
    if (const std::ptrdiff_t first = first_where(finite); first < count) return std::make_pair(static_cast<std::size_t>(first), name);
  return std::nullopt;
}

}  // namespace

void Solver::restore(SolverState state) {
  if (state.positions_at_build.size() != state.particles.size() || state.basal_push.size() != state.particles.size())
    throw std::invalid_argument("sph solver: checkpoint arrays do not fit together");

  particles_ = std::move(state.particles);
  status_ = state.status;
  positions_at_build_ = std::move(state.positions_at_build);
  started_ = state.started;
  if (terrain_) terrain_->restore_smoothed_push(std::move(state.basal_push));
  sound_speed_.assign(particles_.size(), 0.0);
  refresh_sound_speeds();
  // The lists of the interrupted run were built from positions_at_build on the same order.
  const double radius = (2.0 + settings_.neighbour_skin) * settings_.smoothing_length;
  cells_.build(positions_at_build_, radius);
  cells_.neighbour_lists(positions_at_build_, radius, neighbours_, &wall_flags());
  find_active_walls();
}

void Solver::refresh_sound_speeds() {
  const auto& p = particles_;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    sound_speed_[i] = models_[p.material[i]]->wave_speed(point);
  }
}

void Solver::constitutive_update(double dt) {
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  auto& p = particles_;
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const material::ConstitutiveModel& model = *models_[p.material[i]];
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    model.update(point, p.velocity_gradient[i], dt);
    p.stress[i] = point.stress;
    p.pore_pressure[i] = point.pore_pressure;
    sound_speed_[i] = model.wave_speed(point);
  }
}

void Solver::enforce_walls() {
  auto& p = particles_;
  std::uint64_t corrections = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    for (const auto& wall : walls_) {
      const Vec3 offset = {p.position[i][0] - wall.point[0], p.position[i][1] - wall.point[1], p.position[i][2] - wall.point[2]};
      const double distance = dot(offset, wall.normal);
      if (distance >= 0.0) continue;
      for (int d = 0; d < 3; ++d) p.position[i][d] -= distance * wall.normal[d];
      const double normal_speed = dot(p.velocity[i], wall.normal);
      if (normal_speed < 0.0)
        for (int d = 0; d < 3; ++d) p.velocity[i][d] -= normal_speed * wall.normal[d];
      ++corrections;
    }
  }
  status_.wall_corrections += corrections;
}

void Solver::enforce_terrain() {
  if (!terrain_) return;
  const double depth_unit = settings_.particle_spacing > 0.0 ? settings_.particle_spacing : settings_.smoothing_length;  // [m]
  const TerrainGuardCounts counts = terrain_->enforce(particles_, depth_unit);
  status_.terrain_corrections += counts.corrections;
  for (std::size_t bin = 0; bin < 5; ++bin) status_.terrain_correction_depths[bin] += counts.depths[bin];
  status_.terrain_violations += counts.violations;
  status_.off_terrain += counts.outside;
}

double Solver::stable_dt() const { return time_step_limit().dt; }

Solver::TimeStepLimit Solver::time_step_limit() const {
  const auto& p = particles_;
  const double h = settings_.smoothing_length;
  TimeStepLimit result;
  result.dt = settings_.max_dt;
  const auto consider = [&](double dt, const char* limit, std::size_t i) {
    if (dt < result.dt) result = {limit, i, dt};
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const double signal = sound_speed_[i] + std::sqrt(dot(p.velocity[i], p.velocity[i]));
    if (signal > 0) consider(settings_.cfl * h / signal, "sound and flow speed", i);
    const double acceleration = std::sqrt(dot(p.acceleration[i], p.acceleration[i]));
    if (acceleration > 0) consider(settings_.force_factor * std::sqrt(h / acceleration), "acceleration", i);
    if (settings_.viscosity > 0) consider(settings_.viscous_factor * h * h * p.density[i] / settings_.viscosity, "viscosity", i);
  }
  return result;
}

void Solver::update_status() {
  const auto& p = particles_;
  double energy = 0.0, speed = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const double v2 = dot(p.velocity[i], p.velocity[i]);
    energy += 0.5 * p.mass[i] * v2;
    speed = std::max(speed, std::sqrt(v2));
  }
  status_.kinetic_energy = energy;
  status_.max_speed = speed;
  std::size_t soil = 0, listed = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == ParticleKind::soil) {
      ++soil;
      listed += neighbours_.start[i + 1] - neighbours_.start[i];
    }
  status_.mean_neighbours = soil > 0 ? static_cast<double>(listed) / static_cast<double>(soil) : 0.0;
}

namespace {
template <typename TFunction>
void with_kernel(KernelType kernel, TFunction&& function) {
  if (kernel == KernelType::wendland_c2) function(WendlandC2<3>{});
  else function(CubicSpline<3>{});
}
}  // namespace

double Solver::step() {
  const unsigned interval = settings_.last_good_state_interval;
  if (interval > 0 && status_.steps % interval == 0) copy_state(last_good_);
  const double step_start = status_.time;
  const double dt = advance_one_step();
  if (const auto bad = first_non_finite_soil(particles_)) {
    const auto id = particles_.id[bad->first];
    if (interval > 0) {
      if (last_good_.started) {
        restore(std::move(last_good_));
      } else {
        // The first step failed: back to the initial particles, started again from scratch.
        particles_ = std::move(last_good_.particles);
        status_ = last_good_.status;
        started_ = false;
      }
    }
    throw NonFiniteState(id, bad->second, step_start, interval > 0);
  }
  return dt;
}

double Solver::advance_one_step() {
  using Clock = std::chrono::steady_clock;
  auto& timings = status_.timings;
  auto mark = Clock::now();
  // Adds the time since the last mark to `bucket` and moves the mark.
  const auto lap = [&](double& bucket) {
    const auto now = Clock::now();
    bucket += std::chrono::duration<double>(now - mark).count();
    mark = now;
  };
  with_kernel(settings_.kernel, [&](auto kernel) {
    using Kernel = decltype(kernel);
    if (!started_) {
      update_neighbours(true);
      lap(timings.neighbour_search);
      constitutive_update(0.0);  // sound speeds of the initial state
      extrapolate_walls<Kernel>();
      rates_of_deformation<Kernel>();  // also caches the pairs' kernel gradients for the momentum pass
      accelerations<Kernel>();
      if (terrain_) terrain_->smooth_push<Kernel>(particles_, neighbours_, volume_, pair_factor_, settings_.smoothing_length);
      started_ = true;
    }
  });
  lap(timings.integration);
  last_limit_ = time_step_limit();
  const double dt = last_limit_.dt;
  status_.dt = dt;
  auto& p = particles_;
  const auto count = static_cast<std::ptrdiff_t>(p.size());
  // The element-wise updates in parallel too (serial they were 4% of a 5 m Shenzhen step).
  const auto half_kick = [&] {
    const auto all = static_cast<std::ptrdiff_t>(p.size());  // the list build may remake the terrain walls
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t i = 0; i < all; ++i)
      if (p.kind[i] == ParticleKind::soil)
        for (int d = 0; d < 3; ++d) p.velocity[i][d] += 0.5 * dt * p.acceleration[i][d];
  };
  half_kick();
  lap(timings.integration);
  if (terrain_) terrain_->apply_friction(particles_, 0.5 * dt);
  lap(timings.contact);
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i)
    if (p.kind[i] == ParticleKind::soil)
      for (int d = 0; d < 3; ++d) p.position[i][d] += dt * p.velocity[i][d];
  enforce_walls();
  lap(timings.integration);
  enforce_terrain();
  lap(timings.contact);
  if (has_domain_)
    for (std::ptrdiff_t i = 0; i < count; ++i) {
      if (p.kind[i] != ParticleKind::soil) continue;
      const auto& x = p.position[i];
      bool inside = true;
      for (int d = 0; d < 3; ++d) inside = inside && x[d] >= domain_.min[d] && x[d] <= domain_.max[d];
      if (inside) continue;
      p.kind[i] = ParticleKind::departed;
      p.velocity[i] = p.acceleration[i] = {0, 0, 0};
      ++status_.departed;
    }
  lap(timings.integration);
  update_neighbours(false);
  lap(timings.neighbour_search);
  with_kernel(settings_.kernel, [&](auto kernel) {
    using Kernel = decltype(kernel);
    // Wall velocities from the half-step velocities first: the soil's velocity gradient next
    // to a wall must see the wall's current mirror, not last step's (a lag that drives an
    // instability in elastic solids).
    extrapolate_walls<Kernel>();
    lap(timings.walls);
    rates_of_deformation<Kernel>();
    lap(timings.deformation);
    std::uint64_t limited = 0;
    const auto listed = static_cast<std::ptrdiff_t>(p.size());  // the list build may have remade the terrain walls
#pragma omp parallel for schedule(static) reduction(+ : limited)
    for (std::ptrdiff_t i = 0; i < listed; ++i) {
      if (p.kind[i] != ParticleKind::soil) continue;
      const double reference = models_[p.material[i]]->reference_density();
      const double updated = p.density[i] + dt * p.density_rate[i];
      p.density[i] = std::clamp(updated, density_floor_[p.material[i]], settings_.density_ceiling_ratio * reference);
      if (p.density[i] != updated) ++limited;
    }
    status_.density_limited += limited;
    constitutive_update(dt);
    lap(timings.constitutive);
    extrapolate_walls<Kernel>();
    lap(timings.walls);
    accelerations<Kernel>();
    lap(timings.momentum);
    if (terrain_) terrain_->smooth_push<Kernel>(particles_, neighbours_, volume_, pair_factor_, settings_.smoothing_length);
    lap(timings.contact);
  });
  half_kick();
  lap(timings.integration);
  if (terrain_) terrain_->apply_friction(particles_, 0.5 * dt);
  lap(timings.contact);
  status_.time += dt;
  ++status_.steps;
  update_status();
  lap(timings.integration);
  return dt;
}

double Solver::step_towards(double time) {
  const double remaining = time - status_.time;
  const double previous = settings_.max_dt;
  if (stable_dt() > remaining) settings_.max_dt = remaining;
  try {
    const double dt = step();
    settings_.max_dt = previous;
    return dt;
  } catch (...) {
    settings_.max_dt = previous;
    throw;
  }
}

void Solver::advance_to(double time) {
  while (!reached(time)) step_towards(time);
}

}  // namespace runout::sph
