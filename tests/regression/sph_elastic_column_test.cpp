// SPH solver: the fundamental axial mode of a free-free elastic bar (no walls, no gravity):
// period 2 L / c with the bar speed c = sqrt(E / rho) (validation case 4 of docs/sph.md; the bar is
// ten times longer than wide, so the Rayleigh-Love lateral-inertia correction, nu^2 pi^2 k^2 /
// lambda^2 = 4e-4, is negligible), and total energy kept within 1% over five periods without
// damping (case 6), both with the plain kernel gradient and with the corrected one of Bonet &
// Lok (1999) in its energy-consistent momentum form. Walls are left out on purpose: with the
// present wall particles an elastic solid standing on a wall is unstable (docs/sph.md); that is
// terrain contact's work.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <vector>

#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"

namespace {

struct BarRun {
  double period_measured = 0.0, period_expected = 0.0, worst_energy = 0.0;
  std::size_t crossings = 0;
};

BarRun run_bar(bool corrected, int columns = 8) {
  constexpr double kLength = 1.0, kDx = 0.025, kRho = 1000.0;
  constexpr double kYoung = 1e6, kPoisson = 0.3;
  const double bulk = runout::material::bulk_from_young(kYoung, kPoisson);
  const double shear = runout::material::shear_from_young(kYoung, kPoisson);
  const runout::material::LinearElastic solid(bulk, shear, kRho);
  const double bar_speed = std::sqrt(kYoung / kRho);  // 31.6 m/s
  const double period = 2.0 * kLength / bar_speed;    // free-free bar: 0.0632 s
  const int layers = static_cast<int>(kLength / kDx);
  runout::sph::Particles particles;
  // Fundamental free-free mode: v_z = v0 cos(pi z / L), the ends moving against each other.
  constexpr double kAmplitude = 0.01;  // [m/s]: strain ~ v0 / c = 3e-4
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < columns; ++j)
      for (int i = 0; i < columns; ++i) {
        const runout::sph::Vec3 x = {(i + 0.5) * kDx, (j + 0.5) * kDx, (k + 0.5) * kDx};
        particles.add_soil(x, kRho * kDx * kDx * kDx, kRho, runout::material::Matrix3::Zero(), 0);
        particles.velocity.back()[2] = kAmplitude * std::cos(std::numbers::pi * x[2] / kLength);
      }
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.gravity = {0, 0, 0};
  settings.artificial_viscosity_alpha = 0.0;  // a conservative run
  settings.velocity_gradient_correction = corrected;
  runout::sph::Solver solver(std::move(particles), {&solid}, {}, settings);

  // Total energy: kinetic plus the elastic strain energy (sigma_m^2 / 2K + s:s / 4G) V.
  const auto energy = [&]() {
    const auto& p = solver.particles();
    double total = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.kind[i] != runout::sph::ParticleKind::soil) continue;
      const double mean = p.stress[i].trace() / 3.0;
      const runout::material::Matrix3 deviatoric = p.stress[i] - mean * runout::material::Matrix3::Identity();
      const double volume = p.mass[i] / p.density[i];
      const auto& v = p.velocity[i];
      total += 0.5 * p.mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
               (mean * mean / (2.0 * bulk) + deviatoric.squaredNorm() / (4.0 * shear)) * volume;
    }
    return total;
  };
  const double initial_energy = energy();
  // The top's vertical velocity starts at -v0 and crosses zero upwards once a period. Time
  // its crossings over five periods.
  std::vector<double> crossings;
  double worst_energy = 0.0, previous_top = -kAmplitude;
  const double sample = period / 200.0;
  for (double t = sample; t <= 5.2 * period; t += sample) {
    solver.advance_to(t);
    const auto& p = solver.particles();
    double top_velocity = 0.0;
    int top_count = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == runout::sph::ParticleKind::soil && p.position[i][2] > kLength - kDx) {
        top_velocity += p.velocity[i][2];
        ++top_count;
      }
    top_velocity /= top_count;
    if (previous_top < 0.0 && top_velocity >= 0.0)  // linear interpolation of the crossing time
      crossings.push_back(t - sample * top_velocity / (top_velocity - previous_top));
    previous_top = top_velocity;
    worst_energy = std::max(worst_energy, std::abs(energy() - initial_energy) / initial_energy);
  }
  BarRun run;
  run.crossings = crossings.size();
  run.period_expected = period;
  run.period_measured = crossings.size() > 1 ? (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1) : 0.0;
  run.worst_energy = worst_energy;
  std::cout << "elastic bar " << columns << " wide" << (corrected ? ", corrected gradient" : "") << ": period " << run.period_measured << " s against 2L/c = " << period << " s ("
            << 100.0 * (run.period_measured - period) / period << "%), energy drift up to " << 100.0 * worst_energy << "% over "
            << crossings.size() << " periods, " << solver.status().steps << " steps\n";
  return run;
}

TEST(SphElasticBar, TotalEnergyIsKeptWithoutDamping) {
  for (const bool corrected : {false, true}) {
    const BarRun run = run_bar(corrected);
    ASSERT_GE(run.crossings, 4u);
    EXPECT_LT(run.worst_energy, 0.01) << (corrected ? "corrected gradient" : "plain gradient");
  }
}

// With the plain kernel gradient the period is 27.5%, 12.8%, 8.9%, 7.2% longer than 2L/c for
// bars 4, 8, 12, 16 particles wide: the kernel is truncated within 2h of
// the free lateral surfaces, L there is too small and the bar too soft. The corrected gradient
// with its energy-consistent momentum form (SolverSettings::velocity_gradient_correction) is
// exact for linear fields up to the surface: 0.18% (4 wide) and 0.35% (8 wide), measured.
TEST(SphElasticBar, AxialModePeriodMatchesTheBarSpeedWithTheCorrectedGradient) {
  for (const int width : {4, 8}) {
    const BarRun run = run_bar(true, width);
    ASSERT_GE(run.crossings, 4u);
    EXPECT_NEAR(run.period_measured, run.period_expected, 0.03 * run.period_expected) << width << " particles wide";
  }
}

}  // namespace
