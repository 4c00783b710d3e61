// Resume over terrain: a mass released on a slope that runs onto a flat floor, stepped, written
// to a checkpoint file, restored into a new solver (as after a kill) and stepped on; the state
// must equal the uninterrupted run's bit for bit (one OpenMP thread, as CTest runs every test).
// Every material model and every basal friction law, with the terrain's wall particles made
// near the flow (the simulate stage's default) and made up front. Before the checkpoint held
// the terrain's smoothed push, every such resume parted from the uninterrupted run: the first
// half kick after the restore had no friction to apply.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "runout/simulate/solver_files.hpp"
#include "runout/material/dilatancy_model.hpp"
#include "runout/material/drucker_prager.hpp"
#include "runout/material/linear_elastic.hpp"
#include "runout/material/newtonian_fluid.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/wall_particles.hpp"
#include "support.hpp"

namespace {

using runout::material::Matrix3;
using runout::sph::Vec3;

constexpr double kDx = 0.5, kGravity = 9.81, kSlopeDeg = 30.0, kBreakX = 6.0;

double radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

double terrain_height(double x) { return -std::tan(radians(kSlopeDeg)) * std::min(x, kBreakX); }

/// A slope down to x = kBreakX, then flat, as triangles 1 m wide.
runout::sph::TerrainSurface slope_and_floor(const runout::sph::Box3& domain) {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  const std::vector<double> ys = {-2.0, -0.5, 1.0, 2.5, 4.0};
  std::uint32_t columns = 0;
  for (const double y : ys) {
    columns = 0;
    for (double x = -3.0; x <= 30.0 + 1e-9; x += 1.0, ++columns) vertices.push_back({x, y, terrain_height(x)});
  }
  for (std::uint32_t r = 0; r + 1 < ys.size(); ++r)
    for (std::uint32_t c = 0; c + 1 < columns; ++c) {
      const std::uint32_t a = r * columns + c, b = a + 1, d = a + columns, e = d + 1;
      triangles.push_back({a, b, e});
      triangles.push_back({a, e, d});
    }
  return runout::sph::TerrainSurface(vertices, triangles, domain);
}

enum class Friction { constant, weakening, zones };
enum class Walls { near_flow, up_front };

struct Scene {
  runout::sph::Box3 domain{{-2.0, -1.0, -8.0}, {28.0, 3.0, 4.0}};
  runout::sph::TerrainSurface terrain = slope_and_floor(domain);
  std::unique_ptr<runout::material::ConstitutiveModel> model;
};

/// A mass 4 m along the slope, 1.5 m thick, 2 m wide, with a geostatic normal stress (and a
/// hydrostatic pore pressure for the dilatancy model), on the slope with the given friction.
runout::sph::Solver release(const Scene& scene, Friction friction_law, Walls walls) {
  const auto& model = *scene.model;
  const double density = model.reference_density();
  const double theta = radians(kSlopeDeg);
  const Vec3 along = {std::cos(theta), 0.0, -std::sin(theta)}, normal = {std::sin(theta), 0.0, std::cos(theta)};
  const int nx = 8, ny = 4, nz = 3;
  runout::sph::Particles particles;
  for (int c = 0; c < nz; ++c)
    for (int b = 0; b < ny; ++b)
      for (int a = 0; a < nx; ++a) {
        const double s = (a + 0.5) * kDx, y = (b + 0.5) * kDx, n = (c + 0.5) * kDx;
        const Vec3 x = {s * along[0] + n * normal[0], y, s * along[2] + n * normal[2]};
        const double depth = nz * kDx - n;
        const Eigen::Vector3d en(normal[0], normal[1], normal[2]);
        const Matrix3 stress = -density * kGravity * std::cos(theta) * depth * Matrix3::Identity();
        const double pore = model.evolves_pore_pressure() ? -1000.0 * kGravity * std::cos(theta) * depth : 0.0;
        particles.add_soil(x, density * kDx * kDx * kDx, density, stress, 0, pore);
      }
  if (walls == Walls::up_front)
    runout::sph::add_terrain_wall_particles(particles, scene.terrain, scene.domain, kDx, 3, density);
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.particle_spacing = kDx;
  settings.viscosity = model.dynamic_viscosity();
  runout::sph::BasalFriction friction;
  friction.static_angle_rad = radians(25.0);
  friction.weakened_angle_rad = friction_law == Friction::constant ? friction.static_angle_rad : radians(15.0);
  friction.weakening_speed = 1.0;
  std::optional<runout::sph::FrictionZones> zones;
  if (friction_law == Friction::zones) {
    // A 10 deg zone downslope of x = 3 m across the whole width.
    zones.emplace();
    runout::sph::BasalFriction low = friction;
    low.static_angle_rad = low.weakened_angle_rad = radians(10.0);
    zones->laws = {friction, low};
    zones->west = -2.0;
    zones->north = 3.0;
    zones->cell = 0.5;
    zones->columns = 60;
    zones->rows = 8;
    zones->law_index.assign(60 * 8, 0);
    for (int row = 0; row < zones->rows; ++row)
      for (int column = 0; column < zones->columns; ++column)
        if (zones->west + (column + 0.5) * zones->cell > 3.0) zones->law_index[row * zones->columns + column] = 1;
  }
  std::optional<runout::sph::TerrainWallLattice> lattice;
  if (walls == Walls::near_flow) lattice = runout::sph::TerrainWallLattice::over(scene.domain, kDx, 3, density);
  runout::sph::Solver solver(std::move(particles), {&model}, {}, settings,
                             runout::sph::TerrainContact(scene.terrain, friction, std::move(zones), lattice));
  solver.set_domain(scene.domain);
  return solver;
}

/// Differing entries between two runs' particle arrays, every field, walls included.
std::size_t differences(const runout::sph::Particles& a, const runout::sph::Particles& b) {
  if (a.size() != b.size()) return std::max(a.size(), b.size());
  std::size_t count = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    count += a.id[i] != b.id[i] || a.kind[i] != b.kind[i] || a.position[i] != b.position[i] || a.velocity[i] != b.velocity[i] ||
             a.acceleration[i] != b.acceleration[i] || a.density[i] != b.density[i] || a.stress[i] != b.stress[i] ||
             a.pore_pressure[i] != b.pore_pressure[i];
  return count;
}

struct Case {
  const char* name;
  std::unique_ptr<runout::material::ConstitutiveModel> (*make)();
};

std::unique_ptr<runout::material::ConstitutiveModel> elastic() {
  using namespace runout::material;
  return std::make_unique<LinearElastic>(bulk_from_young(2e6, 0.3), shear_from_young(2e6, 0.3), 2000.0);
}
std::unique_ptr<runout::material::ConstitutiveModel> granular() {
  using namespace runout::material;
  return std::make_unique<DruckerPrager>(bulk_from_young(2e6, 0.3), shear_from_young(2e6, 0.3), 2000.0, radians(30.0), 0.0);
}
std::unique_ptr<runout::material::ConstitutiveModel> fluid() {
  return std::make_unique<runout::material::NewtonianFluid>(1800.0, 30.0, 10.0, 7.0, 50.0);
}
std::unique_ptr<runout::material::ConstitutiveModel> dilatant() {
  runout::material::DilatancyParameters parameters;  // Table 1 of Liang et al. (2017), stiffness / 100 for speed
  parameters.water_bulk_modulus /= 100.0;
  parameters.grain_bulk_modulus /= 100.0;
  return std::make_unique<runout::material::DilatancyModel>(parameters);
}

/// Steps to 0.5 s, checkpoints to a file, restores into a new solver and steps 250 more;
/// compares with as many uninterrupted steps.
void expect_bit_identical_resume(const Case& material, Friction friction, Walls walls, const std::string& label) {
  Scene scene;
  scene.model = material.make();
  constexpr int kSecond = 250;
  const auto file = runout::test::temp_path("terrain_restart_" + label) / "checkpoint.h5";
  std::uint64_t first = 0;
  {
    auto interrupted = release(scene, friction, walls);
    while (interrupted.status().time < 0.5) interrupted.step();
    first = interrupted.status().steps;
    runout::simulate::write_checkpoint(file, interrupted.state(), "test");
  }
  auto uninterrupted = release(scene, friction, walls);
  for (std::uint64_t i = 0; i < first + kSecond; ++i) uninterrupted.step();
  auto resumed = release(scene, friction, walls);
  resumed.restore(runout::simulate::read_checkpoint(file));
  for (int i = 0; i < kSecond; ++i) resumed.step();
  const auto& status = uninterrupted.status();
  std::cout << label << ": " << status.steps << " steps to t = " << status.time << " s, max speed " << status.max_speed << " m/s, "
            << status.neighbour_rebuilds << " list builds, " << status.peak_terrain_wall_particles << " terrain walls at most, "
            << differences(uninterrupted.particles(), resumed.particles()) << " differing particles\n";
  EXPECT_GT(status.max_speed, 0.5) << label << ": the mass must be moving";
  EXPECT_GT(status.neighbour_rebuilds, 3u) << label << ": the lists must be rebuilt after the resume";
  EXPECT_EQ(resumed.status().time, status.time) << label;
  EXPECT_EQ(resumed.status().kinetic_energy, status.kinetic_energy) << label;
  EXPECT_EQ(resumed.status().terrain_corrections, status.terrain_corrections) << label;
  EXPECT_EQ(differences(uninterrupted.particles(), resumed.particles()), 0u) << label;
}

const Case kMaterials[] = {{"linear_elastic", elastic}, {"drucker_prager", granular}, {"newtonian_fluid", fluid}, {"dilatancy", dilatant}};

TEST(TerrainRestart, EveryMaterialModelResumesBitIdentically) {
  for (const auto& material : kMaterials)
    expect_bit_identical_resume(material, Friction::weakening, Walls::near_flow, std::string(material.name) + "_weakening");
}

TEST(TerrainRestart, EveryFrictionLawResumesBitIdentically) {
  for (const auto& [friction, name] : {std::pair{Friction::constant, "constant"}, std::pair{Friction::zones, "zones"}})
    expect_bit_identical_resume(kMaterials[3], friction, Walls::near_flow, std::string("dilatancy_") + name);
}

TEST(TerrainRestart, WallsMadeUpFrontResumeBitIdentically) {
  expect_bit_identical_resume(kMaterials[1], Friction::weakening, Walls::up_front, "drucker_prager_up_front");
}

}  // namespace
