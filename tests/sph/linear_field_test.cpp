// SPH solver: a free block of particles moving with a linear velocity field v = A x. The
// corrected kernel gradient (Bonet & Lok 1999) reproduces the gradient of a linear field
// exactly wherever the kernel moment matrix is invertible, also at the block's faces, edges
// and corners, where the kernel is truncated. So every particle's velocity gradient must be A
// and its density rate -rho tr(A): the density, and the volumetric strain the dilatancy model
// reads from it (docs/model.md, eps_v = rho0 / rho - 1), follow the same rate of deformation as
// the stress. The plain gradient is printed for comparison: it is short by about half at a
// face and by more at edges and corners (72% for this block).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"

namespace {

using runout::material::Matrix3;

struct LinearFieldErrors {
  double velocity_gradient = 0.0;  ///< largest |L_i - A|_max / |A|_max over the particles
  double density_rate = 0.0;       ///< largest |rate_i / (-rho_i tr A) - 1|
};

LinearFieldErrors run_block(bool corrected) {
  constexpr int kSide = 6;
  constexpr double kDx = 0.1, kRho = 1000.0;
  // A general velocity gradient [1/s]: volumetric part 0.025 /s, shear and spin in all planes.
  Matrix3 gradient;
  gradient << 0.010, 0.002, 0.000,
              0.000, -0.005, 0.003,
              0.001, 0.000, 0.020;
  const runout::material::LinearElastic solid(1e6, 5e5, kRho);
  runout::sph::Particles particles;
  for (int k = 0; k < kSide; ++k)
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) {
        const runout::sph::Vec3 x = {(i + 0.5) * kDx, (j + 0.5) * kDx, (k + 0.5) * kDx};
        particles.add_soil(x, kRho * kDx * kDx * kDx, kRho, Matrix3::Zero(), 0);
        for (int a = 0; a < 3; ++a)
          particles.velocity.back()[a] = gradient(a, 0) * x[0] + gradient(a, 1) * x[1] + gradient(a, 2) * x[2];
      }
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.gravity = {0, 0, 0};
  settings.artificial_viscosity_alpha = 0.0;  // no forces: the stress starts at zero
  settings.velocity_gradient_correction = corrected;
  const double dt = 1e-6;  // [s]
  settings.max_dt = dt;
  runout::sph::Solver solver(std::move(particles), {&solid}, {}, settings);
  solver.step();
  // The step's deformation pass sees v(n) at x(n+1) = (I + A dt) x(n): the field there is
  // linear with gradient A (I + A dt)^-1.
  const Matrix3 expected = gradient * (Matrix3::Identity() + dt * gradient).inverse();
  const double scale = expected.cwiseAbs().maxCoeff();
  LinearFieldErrors errors;
  const auto& p = solver.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != runout::sph::ParticleKind::soil) continue;
    errors.velocity_gradient = std::max(errors.velocity_gradient, (p.velocity_gradient[i] - expected).cwiseAbs().maxCoeff() / scale);
    // The rate was formed from the density before the step's update, kRho.
    errors.density_rate = std::max(errors.density_rate, std::abs(p.density_rate[i] / (-kRho * expected.trace()) - 1.0));
  }
  std::cout << "linear velocity field, " << (corrected ? "corrected" : "plain") << " gradient, " << kSide << "^3 block: "
            << "largest error of L " << errors.velocity_gradient << ", of the density rate " << errors.density_rate << "\n";
  return errors;
}

TEST(SphLinearField, CorrectedGradientAndDensityRateAreExactUpToTheFreeSurface) {
  const LinearFieldErrors corrected = run_block(true);
  EXPECT_LT(corrected.velocity_gradient, 1e-9);
  EXPECT_LT(corrected.density_rate, 1e-9);
  // The plain gradient is truncated at the faces: what the correction is there for.
  const LinearFieldErrors plain = run_block(false);
  EXPECT_GT(plain.density_rate, 0.3);
}

}  // namespace

// The density floor per material (SolverSettings::material_density_floor_ratio): two free blocks
// of a nearly stress-free solid start to expand isotropically, v = a (x - c), and coast: every
// length grows as 1 + a t, so rho(t) = rho0 / (1 + a t)^3 (the corrected gradient is exact for
// linear fields, test above) until each block's density meets its own floor, 0.9 rho0 for one
// and 0.6 rho0 for the other, where it must stay.
TEST(SphLinearField, DensityStopsAtEachMaterialsOwnFloor) {
  constexpr int kSide = 4;
  constexpr double kDx = 0.1, kRho = 1000.0, kRate = 0.5;  // a [1/s]
  const runout::material::LinearElastic solid(1e-3, 1e-3, kRho);  // [Pa]: forces far below the inertia of the expansion
  runout::sph::Particles particles;
  const double centres[2] = {0.2, 10.2};
  for (std::uint16_t block = 0; block < 2; ++block)
    for (int k = 0; k < kSide; ++k)
      for (int j = 0; j < kSide; ++j)
        for (int i = 0; i < kSide; ++i) {
          const runout::sph::Vec3 x = {centres[block] - 0.2 + (i + 0.5) * kDx, (j + 0.5) * kDx, (k + 0.5) * kDx};
          particles.add_soil(x, kRho * kDx * kDx * kDx, kRho, Matrix3::Zero(), block);
          particles.velocity.back() = {kRate * (x[0] - centres[block]), kRate * (x[1] - 0.2), kRate * (x[2] - 0.2)};
        }
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.gravity = {0, 0, 0};
  settings.artificial_viscosity_alpha = 0.0;
  settings.max_dt = 1e-4;  // [s]
  settings.material_density_floor_ratio = {0.9, 0.6};
  runout::sph::Solver solver(std::move(particles), {&solid, &solid}, {}, settings);
  EXPECT_DOUBLE_EQ(solver.density_floor(0), 0.9 * kRho);
  EXPECT_DOUBLE_EQ(solver.density_floor(1), 0.6 * kRho);

  const auto density_range = [&](std::uint16_t material) {
    double low = INFINITY, high = -INFINITY;
    const auto& p = solver.particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.material[i] == material) low = std::min(low, p.density[i]), high = std::max(high, p.density[i]);
    return std::pair{low, high};
  };
  // Before either floor: 1 / (1 + a t)^3 at t = 0.02 s, 0.97059.
  while (!solver.reached(0.02)) solver.step_towards(0.02);
  const double expected = kRho / std::pow(1.0 + kRate * solver.status().time, 3);
  for (std::uint16_t m = 0; m < 2; ++m) {
    const auto [low, high] = density_range(m);
    EXPECT_NEAR(low / expected, 1.0, 1e-5);
    EXPECT_NEAR(high / expected, 1.0, 1e-5);
  }
  EXPECT_EQ(solver.particles_at_density_floor(), (std::vector<std::size_t>{0, 0}));
  // (1 + a t)^-3 = 0.6 at t = 0.37 s: by 0.45 s both blocks sit on their floors.
  while (!solver.reached(0.45)) solver.step_towards(0.45);
  for (std::uint16_t m = 0; m < 2; ++m) {
    const auto [low, high] = density_range(m);
    EXPECT_DOUBLE_EQ(low, solver.density_floor(m));
    EXPECT_DOUBLE_EQ(high, solver.density_floor(m));
  }
  EXPECT_EQ(solver.particles_at_density_floor(), (std::vector<std::size_t>{kSide * kSide * kSide, kSide * kSide * kSide}));
  EXPECT_GT(solver.status().density_limited, 0u);

  runout::sph::SolverSettings wrong = settings;
  wrong.material_density_floor_ratio = {0.9, 1.5};
  EXPECT_THROW(runout::sph::Solver(runout::sph::Particles{}, {&solid, &solid}, {}, wrong), std::invalid_argument);
}
