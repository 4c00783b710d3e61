// The solver's pair passes (solver.hpp's equations): the velocity gradient and density rate,
// the wall particles' extrapolated state, the accelerations with the terrain's normal push,
// and the artificial stress they add. solver.cpp runs them in its step's phases.
#include <Eigen/Eigenvalues>

#include <cmath>

#include "runout/sph/kernels.hpp"
#include "runout/sph/solver.hpp"
#include "solver_detail.hpp"

namespace runout::sph {

using detail::dot;
using detail::kChunk;
using detail::kMinimumMomentDeterminant;
using material::Matrix3;

namespace {

/// Monaghan's artificial viscosity of a pair, Pi_ij, for approaching pairs only: (-alpha c mu +
/// beta mu^2) / rho_mean with mu = h v.x / (r^2 + 0.01 h^2), over one division. Computed for
/// every pair and kept or dropped without a branch: half the pairs approach, unpredictably,
/// and the mispredictions cost more. \param approach v_ij . x_ij; \param density_sum rho_i + rho_j.
inline double artificial_viscosity(double approach, double r2, double h, double alpha, double beta, double speed, double density_sum) {
  const double distance_term = r2 + 0.01 * h * h;
  const double hv = h * approach;
  return static_cast<double>(approach < 0.0) * 2.0 * hv * (-alpha * speed * distance_term + beta * hv) /
         (distance_term * distance_term * density_sum);
}

/// The push of one terrain pair along its wall's normal n [m/s^2]: the normal part of the
/// pair's force `pair` (the wall's stress and the viscosity) and of the particle's own normal
/// stress n.sigma_i.n on the pair's gradient `grad` (m_j grad_i W_ij) with the weights w_i
/// (`own_weight`) and 1 or 1 / rho_j (`gradient_weight`) of the momentum pass.
inline double terrain_pair_push(const Vec3& n, const Matrix3& own_stress, double own_weight, double gradient_weight, const double (&pair)[3],
                                const Vec3& grad) {
  double normal_stress = 0.0;
  for (int d = 0; d < 3; ++d) normal_stress += n[d] * (own_stress(d, 0) * n[0] + own_stress(d, 1) * n[1] + own_stress(d, 2) * n[2]);
  return dot(Vec3{pair[0], pair[1], pair[2]}, n) + own_weight * normal_stress * gradient_weight * dot(grad, n);
}

}  // namespace

void Solver::compute_artificial_stress() {
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  scratch_.artificial_stress.resize(particles_.size());
  const double epsilon = settings_.artificial_stress;
  auto& p = particles_;
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) {
      scratch_.artificial_stress[i].setZero();
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Matrix3> principal(p.stress[i]);
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      if (principal.eigenvalues()(a) > 0.0) r(a) = -epsilon * principal.eigenvalues()(a) / (p.density[i] * p.density[i]);
    scratch_.artificial_stress[i] = principal.eigenvectors() * r.asDiagonal() * principal.eigenvectors().transpose();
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
  scratch_.volume.resize(particles_.size());
  scratch_.pair_factor.resize(neighbours_.neighbours.size());
  if (correct) scratch_.gradient_correction.assign(particles_.size(), Matrix3::Identity());
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) scratch_.volume[i] = p.mass[i] / p.density[i];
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
        scratch_.pair_factor[k] = 0.0f;
        continue;
      }
      touches_terrain = touches_terrain || (correct && p.wall[j] == kTerrainWall);
      // sqrt and the division run side by side: 1/q = h r / r^2.
      const double r = std::sqrt(r2);
      const double inverse_r2 = 1.0 / r2;
      const double factor = TKernel::gradient_factor(r * inverse_h, h * r * inverse_r2) * gradient_scale;
      scratch_.pair_factor[k] = static_cast<float>(factor);
      const Vec3 vji = {p.velocity[j][0] - vi[0], p.velocity[j][1] - vi[1], p.velocity[j][2] - vi[2]};
      const double volume = scratch_.volume[j];
      const double weight = volume * factor;  // V_j grad_i W_ij = weight x_ij
      if (diffusion > 0.0 && p.kind[j] == ParticleKind::soil) {
        // 2 delta h c sum_j V_j ((rho_i - rho_j) - (rho_i - rho_j)_hydrostatic) (x_ij . grad_i W) / |x_ij|^2,
        // the hydrostatic difference rho0 g . x_ij / c^2 of a column at rest taken out.
        const double c = scratch_.sound_speed[i];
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
        scratch_.gradient_correction[i] = inverse.transpose();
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
      const Vec3& n = wall_normals_[w];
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

const std::vector<Matrix3>& Solver::momentum_weights() {
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  auto& p = particles_;
  // The density weights per particle once, not per pair (a 3 x 3 divided by a scalar is nine divisions).
  scratch_.density_weight.resize(particles_.size());
  // The corrected gradient's momentum form (see SolverSettings::velocity_gradient_correction):
  // a_i = (1 / rho_i) sum_j V_j (sigma_i B_i + sigma_j B_j) grad_i W_ij, B = M^-T. The
  // momentum loop is written for sum_j m_j w_j S_j grad W with S = sigma, w = 1 / rho^2; the
  // corrected form is the same loop with S = sigma B and w = 1 / (rho_i rho_j), the 1 / rho_i
  // applied per particle.
  const bool correct = settings_.velocity_gradient_correction;
  // B is needed no more once sigma B is formed: the same buffer holds it (72 B per particle less).
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    scratch_.density_weight[i] = correct ? 1.0 / p.density[i] : 1.0 / (p.density[i] * p.density[i]);
    if (correct) scratch_.gradient_correction[i] = p.kind[i] == ParticleKind::soil ? Matrix3(p.stress[i] * scratch_.gradient_correction[i]) : p.stress[i];
  }
  return correct ? scratch_.gradient_correction : p.stress;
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
  if (terrain_) terrain_->resize(particles_.size());
  const bool correct = settings_.velocity_gradient_correction;
  const std::vector<Matrix3>& force_stress = momentum_weights();
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const Vec3& xi = p.position[i];
    const Vec3& vi = p.velocity[i];
    // sum_j m_j (sigma_i / rho_i^2) grad W = (sigma_i / rho_i^2) sum_j m_j grad W: the own
    // stress multiplies once, after the loop.
    double a[3] = {0, 0, 0};
    double weighted_gradient[3] = {0, 0, 0};
    // Pairs with terrain wall particles push along that wall's own normal, the terrain's
    // normal over its column, and nothing else: with the particle's own normal a wall column
    // under a steep face, whose pairs push mostly across the face, would push along the flat
    // ground's normal in front of it and launch the particle (docs/sph.md, "Terrain
    // contact"). Along the normal alone the terrain resists no shear (the friction law does
    // that), and the staircase of wall particles under a slope, whose gradient sum leans
    // along the slope, adds no spurious basal shear. The own-stress term of such a pair takes
    // the normal stress n.sigma_i.n; with sigma_i the wall pairs would return about half the
    // particle's shear stress as a no-slip-like traction. A particle with terrain pairs keeps
    // B = I, so the corrected form differs here only in its weights V_j / rho_i.
    double push = 0.0;  // the terrain's normal push [m/s^2], summed over its pairs
    bool touches_terrain = false;
    const double own_scale = correct ? scratch_.density_weight[i] : 1.0;  // 1 / rho_i or 1
    const Matrix3& si = force_stress[i];
    const double wi = scratch_.density_weight[i];
    for (std::uint32_t k = neighbours_.start[i]; k < neighbours_.start[i + 1]; ++k) {
      const std::uint32_t j = neighbours_.neighbours[k];
      // The kernel gradient factor of this pair from the deformation pass (same positions);
      // 0 beyond the support.
      const double cached = scratch_.pair_factor[k];
      if (cached == 0.0) continue;
      const Vec3 rij = {xi[0] - p.position[j][0], xi[1] - p.position[j][1], xi[2] - p.position[j][2]};
      const double r2 = dot(rij, rij);
      const double mj = p.mass[j];
      const double factor = mj * cached;
      const Vec3 grad = {factor * rij[0], factor * rij[1], factor * rij[2]};  // m_j grad_i W_ij
      // The own-stress term's gradient weight: m_j grad W (plain), V_j grad W (corrected).
      const double gradient_weight = correct ? scratch_.density_weight[j] : 1.0;
      const Matrix3& sj = force_stress[j];
      const double wj = own_scale * scratch_.density_weight[j];
      const Vec3 vij = {vi[0] - p.velocity[j][0], vi[1] - p.velocity[j][1], vi[2] - p.velocity[j][2]};
      const double speed = p.kind[j] == ParticleKind::soil ? 0.5 * (scratch_.sound_speed[i] + scratch_.sound_speed[j]) : scratch_.sound_speed[i];
      const double viscous = artificial_viscosity(dot(vij, rij), r2, h, alpha, beta, speed, p.density[i] + p.density[j]);
      double pair[3];
      for (int d = 0; d < 3; ++d) pair[d] = wj * (sj(d, 0) * grad[0] + sj(d, 1) * grad[1] + sj(d, 2) * grad[2]) - viscous * grad[d];
      if (terrain_.has_value() && p.wall[j] == kTerrainWall && p.kind[j] == ParticleKind::wall) {
        const Vec3& n = wall_normals_[j];
        touches_terrain = true;
        // A wall particle pushes only what lies in front of its own face's plane: across a
        // convex edge (a ridge's crest, a cliff's brink) the soil on the other face lies behind
        // it, and its pairs would pull that soil down into the edge.
        if (dot(rij, n) <= 0.0) continue;
        const double pair_push = terrain_pair_push(n, si, wi, gradient_weight, pair, grad);
        for (int d = 0; d < 3; ++d) a[d] += pair_push * n[d];
        push += pair_push;
        continue;
      }
      for (int d = 0; d < 3; ++d) {
        a[d] += pair[d];
        weighted_gradient[d] += gradient_weight * grad[d];
      }
      if (with_artificial_stress && p.kind[j] == ParticleKind::soil) {
        const Matrix3 term =
            std::pow(TKernel::value(std::sqrt(r2), h) / reference_kernel, exponent) * (scratch_.artificial_stress[i] + scratch_.artificial_stress[j]);
        for (int d = 0; d < 3; ++d) a[d] += term(d, 0) * grad[0] + term(d, 1) * grad[1] + term(d, 2) * grad[2];
      }
    }
    if (touches_terrain) {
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

template void Solver::rates_of_deformation<WendlandC2<3>>();
template void Solver::rates_of_deformation<CubicSpline<3>>();
template void Solver::extrapolate_walls<WendlandC2<3>>();
template void Solver::extrapolate_walls<CubicSpline<3>>();
template void Solver::accelerations<WendlandC2<3>>();
template void Solver::accelerations<CubicSpline<3>>();

}  // namespace runout::sph
