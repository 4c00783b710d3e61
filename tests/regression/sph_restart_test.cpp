// SPH solver: run, checkpoint, restart from the file, continue: the final state equals the
// uninterrupted run's bit for bit (validation case 7 of docs/sph.md; one OpenMP thread, as CTest
// runs every test).

#include <gtest/gtest.h>

#include <cmath>

#include "../sph/scene_builder.hpp"
#include "runout/simulate/solver_files.hpp"
#include "runout/material/newtonian_fluid.hpp"
#include "runout/sph/solver.hpp"
#include "runout/core/error.hpp"
#include "support.hpp"

namespace {

runout::sph::Solver sloshing_box(const runout::material::NewtonianFluid& water) {
  constexpr double kDx = 0.05, kRho = 1000.0;
  // A water block released against one side of a box: it moves, so neighbour lists are
  // rebuilt and particles reordered during the run.
  auto scene = runout::test::box_scene(6, 4, 8, kDx, 12 * kDx, 4 * kDx, 3, kRho,
                                       [&](const runout::sph::Vec3&, double& density, runout::material::Matrix3& stress) {
                                         density = kRho;
                                         stress.setZero();
                                       });
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.viscosity = 1e-3;
  settings.density_diffusion = 0.1;
  return runout::sph::Solver(std::move(scene.particles), {&water}, scene.walls, settings);
}

TEST(SphRestart, ContinuesBitIdenticallyFromACheckpoint) {
  const runout::material::NewtonianFluid water(1000.0, 20.0, 1e-3, 7.0);
  const auto folder = runout::test::temp_path("sph_restart");
  auto uninterrupted = sloshing_box(water);
  auto interrupted = sloshing_box(water);
  for (int i = 0; i < 300; ++i) interrupted.step();
  runout::simulate::write_checkpoint(folder / "checkpoint.h5", interrupted.state(), "test");
  // A new solver (as after a kill), restored from the file.
  auto resumed = sloshing_box(water);
  resumed.restore(runout::simulate::read_checkpoint(folder / "checkpoint.h5"));
  for (int i = 0; i < 600; ++i) uninterrupted.step();
  for (int i = 0; i < 300; ++i) resumed.step();

  EXPECT_GT(uninterrupted.status().neighbour_rebuilds, 2u) << "the case must rebuild its lists";
  EXPECT_GT(uninterrupted.status().max_speed, 0.1);
  EXPECT_EQ(resumed.status().steps, uninterrupted.status().steps);
  EXPECT_EQ(resumed.status().time, uninterrupted.status().time);
  const auto& a = uninterrupted.particles();
  const auto& b = resumed.particles();
  ASSERT_EQ(a.size(), b.size());
  std::size_t differences = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    differences += a.id[i] != b.id[i] || a.position[i] != b.position[i] || a.velocity[i] != b.velocity[i] ||
                   a.density[i] != b.density[i] || a.stress[i] != b.stress[i];
  }
  EXPECT_EQ(differences, 0u);
}

TEST(SphRestart, RejectsFilesThatAreNotCheckpoints) {
  const auto folder = runout::test::temp_path("sph_restart_bad");
  EXPECT_THROW(runout::simulate::read_checkpoint(folder / "missing.h5"), runout::InputDataError);
}

}  // namespace
