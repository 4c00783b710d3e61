// Terrain contact on hard terrain shapes: a Drucker-Prager mass dropped or released
// onto a 90-degree V valley, over a 70-degree cliff, onto a sharp ridge, onto a single-triangle
// spike, onto sliver and near-degenerate triangles, starting exactly on edges and vertices,
// into a closed pit, and into and off a 79-degree step one grid cell wide. Each run is at least
// 1e5 particle-steps; after every step no particle may be below the surface (checked by brute
// force over all triangles, independently of the solver's grid), no state may be non-finite,
// mass is conserved, and the mechanical energy (kinetic + gravitational + elastic strain
// energy) of this dissipative run may not rise.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include "runout/material/drucker_prager.hpp"
#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/wall_particles.hpp"

namespace {

using runout::material::Matrix3;
using runout::sph::Vec3;
using Triangles = std::vector<std::array<std::uint32_t, 3>>;

constexpr double kDx = 0.1, kDensity = 2000.0, kGravity = 9.81;

struct Terrain {
  std::vector<Vec3> vertices;
  Triangles triangles;
};

/// A grid of (n + 1) x (n + 1) vertices over [x0, x0 + n s] x [y0, y0 + n s] with z = f(x, y).
Terrain grid(double x0, double y0, int n, double step, const std::function<double(double, double)>& height) {
  Terrain t;
  for (int r = 0; r <= n; ++r)
    for (int c = 0; c <= n; ++c) t.vertices.push_back({x0 + c * step, y0 + r * step, height(x0 + c * step, y0 + r * step)});
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const std::uint32_t a = r * (n + 1) + c, b = a + 1, d = a + n + 1, e = d + 1;
      t.triangles.push_back({a, b, e});
      t.triangles.push_back({a, e, d});
    }
  return t;
}

/// Height of the terrain at (x, y) by brute force over every triangle (the check does not
/// share code with the solver's gridded lookup); NaN outside.
double brute_force_height(const Terrain& t, double x, double y) {
  for (const auto& tri : t.triangles) {
    const Vec3 &a = t.vertices[tri[0]], &b = t.vertices[tri[1]], &c = t.vertices[tri[2]];
    const double det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if (std::abs(det) < 1e-300) continue;
    const double s = ((x - a[0]) * (c[1] - a[1]) - (y - a[1]) * (c[0] - a[0])) / det;
    const double u = ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])) / det;
    if (s < -1e-9 || u < -1e-9 || s + u > 1 + 1e-9) continue;
    return a[2] + s * (b[2] - a[2]) + u * (c[2] - a[2]);
  }
  return NAN;
}

struct HardCase {
  std::string name;
  std::function<Terrain()> terrain;
  Vec3 blob_corner;        ///< lowest corner of the blob (its particles start at corner + (i + 1/2) dx)
  int nx = 5, ny = 5, nz = 4;
  Vec3 initial_velocity{0, 0, 0};
  double duration = 1.0;   ///< [s]
  bool on_surface = false;  ///< the blob's bottom layer starts exactly on the surface, on vertices and edges
};

void PrintTo(const HardCase& c, std::ostream* out) { *out << c.name; }

struct HardRun {
  double particle_steps = 0.0;
  std::size_t below = 0, non_finite = 0;
  double largest_rise = 0.0, energy_scale = 1.0;
  runout::sph::SolverStatus status;
};

/// The Courant number of the suite as first built (each run at least 1e5 particle-steps).
constexpr double kSuiteCourant = 0.2;

HardRun run_case(const HardCase& scene, double courant = kSuiteCourant) {
  const Terrain terrain = scene.terrain();
  const runout::material::DruckerPrager soil(runout::material::bulk_from_young(1e6, 0.3), runout::material::shear_from_young(1e6, 0.3),
                                              kDensity, 30.0 * std::numbers::pi / 180.0, 0.0);
  runout::sph::Particles particles;
  double mass = 0.0;
  for (int k = 0; k < scene.nz; ++k)
    for (int j = 0; j < scene.ny; ++j)
      for (int i = 0; i < scene.nx; ++i) {
        Vec3 x = {scene.blob_corner[0] + (i + 0.5) * kDx, scene.blob_corner[1] + (j + 0.5) * kDx, scene.blob_corner[2] + (k + 0.5) * kDx};
        if (scene.on_surface) {
          // On the surface: xy on the terrain's vertices and edge midpoints (the blob corner and
          // spacing are chosen so), z on the surface for the bottom layer.
          x = {scene.blob_corner[0] + i * kDx, scene.blob_corner[1] + j * kDx, 0.0};
          x[2] = brute_force_height(terrain, x[0], x[1]) + k * kDx;
        }
        particles.add_soil(x, kDensity * kDx * kDx * kDx, kDensity, Matrix3::Zero(), 0);
        particles.velocity.back() = scene.initial_velocity;
        mass += kDensity * kDx * kDx * kDx;
      }
  const std::size_t soil_count = particles.size();
  runout::sph::Box3 domain{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
  for (const auto& v : terrain.vertices)
    for (int d = 0; d < 3; ++d) {
      domain.min[d] = std::min(domain.min[d], v[d]);
      domain.max[d] = std::max(domain.max[d], v[d]);
    }
  domain.max[2] += 2.0;  // room above the terrain for the dropped blob
  const runout::sph::TerrainSurface surface(terrain.vertices, terrain.triangles, domain);
  runout::sph::add_terrain_wall_particles(particles, surface, domain, kDx, 3, kDensity);

  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.particle_spacing = kDx;
  settings.cfl = courant;
  runout::sph::BasalFriction friction;
  friction.static_angle_rad = friction.weakened_angle_rad = 25.0 * std::numbers::pi / 180.0;
  runout::sph::Solver solver(std::move(particles), {&soil}, {}, settings, runout::sph::TerrainContact(surface, friction));
  solver.set_domain(domain);

  // Total mechanical energy: kinetic + gravitational + the elastic strain energy the stress
  // stores, V (p^2 / (2 K) + J2 / (2 G)) (the blob starts unstressed). Without the last term a
  // blob that bounces looks as if it gained energy: impact stores kinetic energy elastically
  // and the rebound gives it back.
  const double bulk = runout::material::bulk_from_young(1e6, 0.3), shear = runout::material::shear_from_young(1e6, 0.3);
  const auto energy = [&]() {
    const auto& p = solver.particles();
    double e = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == runout::sph::ParticleKind::soil) {
        const double mean = p.stress[i].trace() / 3.0;
        const Matrix3 deviator = p.stress[i] - mean * Matrix3::Identity();
        const double j2 = 0.5 * deviator.squaredNorm();
        e += p.mass[i] * (0.5 * (p.velocity[i][0] * p.velocity[i][0] + p.velocity[i][1] * p.velocity[i][1] +
                                 p.velocity[i][2] * p.velocity[i][2]) +
                          kGravity * p.position[i][2]) +
             p.mass[i] / p.density[i] * (mean * mean / (2.0 * bulk) + j2 / (2.0 * shear));
      }
    return e;
  };
  const double energy_scale = mass * kGravity * scene.nz * kDx;  // the blob's own potential-energy scale
  double lowest_energy = energy(), largest_rise = 0.0;
  std::size_t below = 0, non_finite = 0, steps = 0;
  double deepest = 0.0, largest_speed = 0.0;
  while (solver.status().time < scene.duration) {
    solver.step();
    ++steps;
    const auto& p = solver.particles();
    double total_mass = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.kind[i] == runout::sph::ParticleKind::wall) continue;
      total_mass += p.mass[i];
      const auto& x = p.position[i];
      if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]) || !p.stress[i].allFinite()) {
        ++non_finite;
        continue;
      }
      const auto& v = p.velocity[i];
      largest_speed = std::max(largest_speed, std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
      const double ground = brute_force_height(terrain, x[0], x[1]);
      if (std::isfinite(ground) && x[2] < ground - 1e-9) {
        ++below;
        deepest = std::max(deepest, ground - x[2]);
      }
    }
    EXPECT_EQ(total_mass, mass) << "mass changed at step " << steps;
    const double e = energy();
    largest_rise = std::max(largest_rise, e - lowest_energy);
    lowest_energy = std::min(lowest_energy, e);
    if (non_finite > 0) break;
  }
  const double particle_steps = static_cast<double>(steps) * static_cast<double>(soil_count);
  std::cout << scene.name << " (C_cfl " << courant << "): " << steps << " steps, " << particle_steps << " particle-steps, " << below
            << " particle-steps below the surface (deepest " << deepest << " m), " << non_finite << " non-finite, guard corrections "
            << solver.status().terrain_corrections << ", largest energy rise " << largest_rise / energy_scale
            << " of m g H_blob, particle-steps off the terrain " << solver.status().off_terrain << ", departed "
            << solver.status().departed << ", largest speed " << largest_speed << " m/s; guard depths [dx] <0.001 / <0.01 / <0.1 / <0.5 / more:";
  for (const auto count : solver.status().terrain_correction_depths) std::cout << " " << count;
  std::cout << "\n";
  return {particle_steps, below, non_finite, largest_rise, energy_scale, solver.status()};
}

class TerrainHardCase : public ::testing::TestWithParam<HardCase> {};
class TerrainHardCaseEnergy : public ::testing::TestWithParam<HardCase> {};
class TerrainHardCaseDefaultStep : public ::testing::TestWithParam<HardCase> {};

TEST_P(TerrainHardCase, NoLeakNoNaNMassKept) {
  const HardRun run = run_case(GetParam());
  EXPECT_GE(run.particle_steps, 1e5);
  EXPECT_EQ(run.below, 0u);
  EXPECT_EQ(run.non_finite, 0u);
  EXPECT_EQ(run.status.terrain_violations, 0u);
  // The guard's corrections deeper than round-off (1e-3 dx): particles the wall layers let
  // through. Under 1% of the particle-steps, the bound set before the depths were measured.
  const auto& depths = run.status.terrain_correction_depths;
  const double deep = static_cast<double>(depths[1] + depths[2] + depths[3] + depths[4]);
  EXPECT_LT(deep / run.particle_steps, 0.01) << "deep guard corrections";
}

TEST_P(TerrainHardCaseEnergy, EnergyNeverRises) {
  const HardRun run = run_case(GetParam());
  EXPECT_LE(run.largest_rise, 0.01 * run.energy_scale) << "mechanical energy rose in a dissipative run";
}

// The same cases at the solver's default Courant number (0.4, twice the suite's step): no leak,
// no NaN, mass kept, and the same energy bound. Measured over C_cfl = 0.2 ... 1.0
// (docs/sph.md, "Time step"): no case leaked or diverged even at 1.0; the energy bound held up
// to 0.5 and failed at 0.6 (spike 0.045) and 0.8 (spike 0.047, cliff 0.018). At 0.4 the spike
// comes to 0.0099967 of m g H_blob, just under the bound: its rise is trajectory noise of
// that size (0.0022 at 0.5, 0.0018 at 1.0), as the cliff's and the ridge's are at 0.2.
TEST_P(TerrainHardCaseDefaultStep, NoLeakNoNaNMassKeptEnergyBounded) {
  const HardRun run = run_case(GetParam(), runout::sph::SolverSettings{}.cfl);
  EXPECT_EQ(run.below, 0u);
  EXPECT_EQ(run.non_finite, 0u);
  EXPECT_EQ(run.status.terrain_violations, 0u);
  EXPECT_LE(run.largest_rise, 0.01 * run.energy_scale) << "mechanical energy rose in a dissipative run";
}

Terrain v_valley() { return grid(-1.5, -1.5, 30, 0.1, [](double, double y) { return std::abs(y); }); }
Terrain cliff() {
  // A plateau at 1.5 m, a face at 70 deg to the horizontal, flat ground at 0 beyond.
  const double run = 1.5 / std::tan(70.0 * std::numbers::pi / 180.0);
  return grid(-1.5, -1.0, 40, 0.1, [run](double x, double) {
    if (x <= 0.0) return 1.5;
    if (x >= run) return 0.0;
    return 1.5 * (1.0 - x / run);
  });
}
Terrain ridge() { return grid(-1.5, -1.5, 30, 0.1, [](double, double y) { return 2.0 - 2.0 * std::abs(y); }); }
Terrain spike() {
  Terrain t = grid(-1.5, -1.5, 15, 0.2, [](double, double) { return 0.0; });
  t.vertices[8 * 16 + 7][2] = 1.0;  // one vertex at (-0.1, 0.1) a metre up: one sharp spike
  return t;
}
Terrain slivers() {
  // A fan of 200 triangles from one corner of a square on a gentle 5-degree slope: needles of
  // 0.9 deg apex angle, tens of times longer than wide, meeting in one vertex.
  Terrain t;
  const double slope = std::tan(5.0 * std::numbers::pi / 180.0);
  const auto z = [slope](double x) { return -slope * x; };
  t.vertices.push_back({-1.5, -1.5, z(-1.5)});
  const int fan = 200;
  for (int k = 0; k <= fan; ++k) {
    // Points along the far edges of the square: x = 1.5 for the first half, y = 1.5 for the second.
    const double s = 6.0 * k / fan;
    const Vec3 point = s <= 3.0 ? Vec3{1.5, -1.5 + s, z(1.5)} : Vec3{1.5 - (s - 3.0), 1.5, z(1.5 - (s - 3.0))};
    t.vertices.push_back(point);
  }
  for (std::uint32_t k = 1; k <= static_cast<std::uint32_t>(fan); ++k) t.triangles.push_back({0, k, k + 1});
  return t;
}
Terrain pit() { return grid(-1.5, -1.5, 30, 0.1, [](double x, double y) { return 0.6 * (x * x + y * y); }); }
Terrain step_face() {
  // Ground at 0 for x <= 0 rising by 2.5 dx to a bench over one 0.05 m grid cell (a face at
  // 79 deg, a normal 0.2 from horizontal), the shape of a pit's rim in a DEM where a bed or a
  // quarry drops two particle spacings within one cell.
  return grid(-1.5, -1.0, 60, 0.05, [](double x, double) { return x <= 0.0 ? 0.0 : x >= 0.05 ? 0.25 : 0.25 * x / 0.05; });
}
Terrain gentle_grid() { return grid(-1.5, -1.5, 30, 0.1, [](double x, double) { return -0.2 * x; }); }

const HardCase kVValley{"v_valley_90deg", v_valley, {-0.25, -0.25, 0.4}};
const HardCase kCliff{"cliff_70deg", cliff, {-0.6, -0.25, 1.5}, 5, 5, 4, {2.0, 0.0, 0.0}};
const HardCase kRidge{"sharp_ridge", ridge, {-0.25, -0.25, 2.1}};
const HardCase kSpike{"single_triangle_spike", spike, {-0.35, -0.15, 1.1}};
const HardCase kSlivers{"slivers", slivers, {-0.25, -0.25, 0.3}};
const HardCase kOnEdges{"start_on_edges_and_vertices", gentle_grid, {-0.2, -0.2, 0.0}, 5, 5, 4, {0, 0, 0}, 1.0, true};
const HardCase kPit{"closed_pit", pit, {-0.25, -0.25, 0.6}};
// A blob driven at 3 m/s into the face (its foot at x = 0) and one run off the bench over it.
const HardCase kStepUp{"into_a_79deg_step", step_face, {-0.9, -0.25, 0.0}, 5, 5, 4, {3.0, 0.0, 0.0}};
const HardCase kStepDown{"off_a_79deg_step", step_face, {0.1, -0.25, 0.25}, 5, 5, 4, {-3.0, 0.0, 0.0}};

std::string case_name(const ::testing::TestParamInfo<HardCase>& param_info) { return param_info.param.name; }

INSTANTIATE_TEST_SUITE_P(Shapes, TerrainHardCase, ::testing::Values(kVValley, kCliff, kRidge, kSpike, kSlivers, kOnEdges, kPit, kStepUp, kStepDown),
                         case_name);
// Largest energy rise as a share of the blob's m g H, measured 2026-12-25 with the solver's
// default (corrected) gradient, at C_cfl 0.2 / 0.4: V valley 0 / 0, cliff 0 / 0, ridge 0.0065 /
// 1e-15, spike 6e-16 / 6e-16, slivers 3e-16 / 1e-16, on vertices 8.8e-7 / 1.0e-6, pit 8e-15 /
// 9e-15, into the step 1.6e-5 / 2.6e-6, off the step 0 / 4.5e-5 (limit 0.01). Before each
// terrain pair pushed along its own wall's normal, and only soil in front of that wall's face
// (docs/sph.md, "Steep faces and convex edges"), the pairs pushed along the normal under the
// soil particle: the step case gained 0.70 m g H at C_cfl 0.4 (12 m/s from a 3 m/s start), the
// cliff 0.0078 and the ridge 0.0052, and the ridge sat at 0.0097 at C_cfl 0.2, 0.0047-0.0100
// over C_cfl 0.18-0.22: the wall particles under the crest pulled the soil of the other face
// down into the edge, and the guard's lift added potential energy.
INSTANTIATE_TEST_SUITE_P(Shapes, TerrainHardCaseEnergy, ::testing::Values(kVValley, kCliff, kRidge, kSpike, kSlivers, kOnEdges, kPit, kStepUp, kStepDown),
                         case_name);

INSTANTIATE_TEST_SUITE_P(Shapes, TerrainHardCaseDefaultStep,
                         ::testing::Values(kVValley, kCliff, kRidge, kSpike, kSlivers, kOnEdges, kPit, kStepUp, kStepDown), case_name);

}  // namespace
