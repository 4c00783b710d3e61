// SPH solver: a step that leaves a NaN in a particle's state is undone. A column of elastic
// soil settles under gravity; at a chosen constitutive call its model returns a NaN stress
// (as a model meeting a state it cannot handle would). The step must throw NonFiniteState
// naming the field, with the solver back, bit for bit, at its last good copy of the state, and
// the run must go on from there as if the failed step had never been taken.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cmath>
#include <limits>

#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"
#include "scene_builder.hpp"

namespace {

using runout::material::Matrix3;

/// Linear elasticity that writes a NaN into the stress at its `poisoned_call`-th update.
class PoisonedElastic final : public runout::material::ConstitutiveModel {
 public:
  PoisonedElastic(double bulk_modulus, double shear_modulus, double density, long poisoned_call)
      : elastic_(bulk_modulus, shear_modulus, density), poisoned_call_(poisoned_call) {}
  std::string method_name() const override { return "poisoned_elastic"; }
  void update(runout::material::MaterialPoint& point, const Matrix3& velocity_gradient, double dt) const override {
    elastic_.update(point, velocity_gradient, dt);
    if (calls_.fetch_add(1) == poisoned_call_) point.stress(2, 2) = std::numeric_limits<double>::quiet_NaN();
  }
  double wave_speed(const runout::material::MaterialPoint& point) const override { return elastic_.wave_speed(point); }
  double reference_density() const override { return elastic_.reference_density(); }

 private:
  runout::material::LinearElastic elastic_;
  long poisoned_call_;
  mutable std::atomic<long> calls_{0};
};

bool same_state(const runout::sph::Particles& a, const runout::sph::Particles& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a.id[i] != b.id[i] || a.position[i] != b.position[i] || a.velocity[i] != b.velocity[i] || a.density[i] != b.density[i] ||
        a.stress[i] != b.stress[i])
      return false;
  return true;
}

/// Runs the column with a NaN in the stress during step `poisoned_step` (1-based), the state
/// copied every `interval` steps; expects the throw and the solver back at step `back_at`,
/// then going on exactly as a run without the NaN.
void expect_undone(long poisoned_step, unsigned interval, std::uint64_t back_at) {
  constexpr double kDx = 0.1, kRho = 2000.0;  // [m], [kg/m^3]
  constexpr int kColumns = 4, kLayers = 6;
  constexpr long kParticles = kColumns * kColumns * kLayers;
  const auto scene = runout::test::box_scene(kColumns, kColumns, kLayers, kDx, kColumns * kDx, kColumns * kDx, 3, kRho,
                                             [&](const runout::sph::Vec3&, double& density, Matrix3& stress) {
                                               density = kRho;
                                               stress.setZero();
                                             });
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.particle_spacing = kDx;
  settings.last_good_state_interval = interval;
  // One update per particle at the start and in each step.
  const PoisonedElastic model(1e6, 6e5, kRho, poisoned_step * kParticles + 7);  // [Pa]
  const runout::material::LinearElastic clean(1e6, 6e5, kRho);
  runout::sph::Solver solver(scene.particles, {&model}, scene.walls, settings);
  runout::sph::Solver reference(scene.particles, {&clean}, scene.walls, settings);
  for (std::uint64_t k = 0; k < back_at; ++k) reference.step();
  const runout::sph::SolverState good = reference.state();
  for (long k = 1; k < poisoned_step; ++k) solver.step();
  try {
    solver.step();
    FAIL() << "the poisoned step did not throw";
  } catch (const runout::sph::NonFiniteState& error) {
    EXPECT_EQ(error.field, "stress");
    EXPECT_TRUE(error.rolled_back);
    EXPECT_NE(std::string(error.what()).find("non-finite stress in particle " + std::to_string(error.particle_id)), std::string::npos)
        << error.what();
  }
  EXPECT_EQ(solver.status().steps, back_at);
  EXPECT_EQ(solver.status().time, good.status.time);
  EXPECT_TRUE(same_state(solver.particles(), good.particles)) << "the solver must hold the last good state";
  // From the state it was put back to, the run goes on exactly as an unpoisoned one does.
  for (int k = 0; k < 10; ++k) {
    solver.step();
    reference.step();
  }
  EXPECT_TRUE(same_state(solver.particles(), reference.particles()));
}

TEST(SphNonFinite, AStepLeavingANanIsUndoneAndNamed) {
  expect_undone(21, 1, 20);  // a copy before every step: back to the step before
  expect_undone(24, 10, 20);  // the default, every 10th step: back to step 20
}
}  // namespace
