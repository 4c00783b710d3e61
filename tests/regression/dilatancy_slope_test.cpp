// Scene test: a saturated soil mass of the dilatancy model of Liang et al. (2017) on a
// planar slope that runs out onto a flat floor, loose (m0 = 0.57 < m_eq) against dense
// (m0 = 0.66 > m_crit), everything else equal. The reference is the observation the paper's
// model was built to explain, Iverson, Reid, Iverson, LaHusen, Logan, Mann & Brien (2000),
// "Acute sensitivity of landslide rates to initial soil porosity", Science 290:513-516: in the
// same flume, loose soil liquefied and ran out, dense soil dilated, its pore pressure fell and it
// crept or stopped. The test asks for that contrast: the loose mass runs out at least three
// times as far as the dense one (the flume masses differed by far more).
//
// The water and grain moduli are scaled down by 20 (K_m = 2.5e8 Pa, still 39 K_1, the
// undrained bound of docs/shenzhen.md) so the time step allows a CI run; the mass is small (dx 0.5 m).

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <vector>

#include "runout/material/dilatancy_model.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/wall_particles.hpp"

namespace {

using runout::material::DilatancyModel;
using runout::material::DilatancyParameters;
using runout::material::Matrix3;
using runout::sph::Vec3;

constexpr double kDx = 0.5, kGravity = 9.81, kWaterDensity = 1000.0;
constexpr double kSlopeDeg = 25.0;
constexpr double kBreakX = 14.0;  // the slope meets the flat floor here [m]

double radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

/// z(x) of the terrain: a slope of kSlopeDeg down to x = kBreakX, then flat.
double terrain_height(double x) { return -std::tan(radians(kSlopeDeg)) * std::min(x, kBreakX); }

void slope_and_floor(std::vector<Vec3>& vertices, std::vector<std::array<std::uint32_t, 3>>& triangles) {
  std::vector<double> xs;
  for (double x = -4.0; x <= 60.0 + 1e-9; x += 1.0) xs.push_back(x);
  const std::vector<double> ys = {-2.0, -0.5, 1.0, 2.5, 4.0};
  const auto columns = static_cast<std::uint32_t>(xs.size());
  for (const double y : ys)
    for (const double x : xs) vertices.push_back({x, y, terrain_height(x)});
  for (std::uint32_t r = 0; r + 1 < ys.size(); ++r)
    for (std::uint32_t c = 0; c + 1 < columns; ++c) {
      const std::uint32_t a = r * columns + c, b = a + 1, d = a + columns, e = d + 1;
      triangles.push_back({a, b, e});
      triangles.push_back({a, e, d});
    }
}

struct SlopeRun {
  double largest_displacement = 0.0;  ///< L_M of docs/model.md [m]
  double centre_displacement = 0.0;   ///< of the centre of mass [m]
  double final_kinetic_energy = 0.0;  ///< [J]
  double peak_kinetic_energy = 0.0;
  double mean_final_pore_ratio = 0.0;  ///< mean u_f / sigma_t over the mass at the end
  runout::sph::SolverStatus status;
};

/// A mass 8 m along the slope, 2 m thick and 2 m wide, infinite-slope geostatic stress with
/// K0 = 0.5, hydrostatic pore pressure to its surface, released at t = 0 for `duration`.
SlopeRun release(double solid_fraction, double duration, bool dilatancy = true, bool excess_pore_pressure = true) {
  DilatancyParameters parameters;
  parameters.initial_solid_fraction = solid_fraction;
  parameters.dilatancy = dilatancy;
  parameters.excess_pore_pressure = excess_pore_pressure;
  parameters.water_bulk_modulus /= 20.0;
  parameters.grain_bulk_modulus /= 20.0;
  const DilatancyModel model(parameters);
  const double density = model.reference_density();
  const double theta = radians(kSlopeDeg);
  const Vec3 along = {std::cos(theta), 0.0, -std::sin(theta)}, normal = {std::sin(theta), 0.0, std::cos(theta)};
  const int nx = 16, ny = 4, nz = 4;
  const double thickness = nz * kDx;
  runout::sph::Particles particles;
  for (int c = 0; c < nz; ++c)
    for (int b = 0; b < ny; ++b)
      for (int a = 0; a < nx; ++a) {
        const double s = 1.0 + (a + 0.5) * kDx, y = (b + 0.5) * kDx, n = (c + 0.5) * kDx;
        const Vec3 x = {s * along[0] + n * normal[0], y, s * along[2] + n * normal[2]};
        const double depth = thickness - n;
        // Infinite slope: sigma_nn = -rho g cos(theta) d, sigma_sn = rho g sin(theta) d,
        // sigma_ss = sigma_yy = K0 sigma_nn.
        const double sigma_nn = -density * kGravity * std::cos(theta) * depth;
        const double sigma_sn = density * kGravity * std::sin(theta) * depth;
        const Eigen::Vector3d en(normal[0], normal[1], normal[2]), es(along[0], along[1], along[2]), ey(0, 1, 0);
        const Matrix3 stress = sigma_nn * en * en.transpose() + sigma_sn * (es * en.transpose() + en * es.transpose()) +
                               0.5 * sigma_nn * (es * es.transpose() + ey * ey.transpose());
        const double pore = -kWaterDensity * kGravity * std::cos(theta) * depth;
        particles.add_soil(x, density * kDx * kDx * kDx, density, stress, 0, pore);
      }
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  slope_and_floor(vertices, triangles);
  const runout::sph::Box3 domain{{-2.0, -1.0, -12.0}, {58.0, 3.0, 4.0}};
  const runout::sph::TerrainSurface terrain(vertices, triangles, domain);
  runout::sph::add_terrain_wall_particles(particles, terrain, domain, kDx, 3, density);
  std::vector<Vec3> start;
  for (std::size_t i = 0; i < particles.size(); ++i) start.push_back(particles.position[i]);

  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * kDx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.particle_spacing = kDx;
  runout::sph::BasalFriction friction;
  friction.static_angle_rad = friction.weakened_angle_rad = radians(30.0);
  runout::sph::Solver solver(std::move(particles), {&model}, {}, settings, runout::sph::TerrainContact(terrain, friction));
  solver.set_domain(domain);

  SlopeRun run;
  for (double t = 0.5; t <= duration + 1e-9; t += 0.5) {
    while (!solver.reached(t)) solver.step_towards(t);
    run.peak_kinetic_energy = std::max(run.peak_kinetic_energy, solver.status().kinetic_energy);
  }
  const auto& p = solver.particles();
  double mass = 0.0, ratio = 0.0;
  Vec3 moved = {0, 0, 0};
  int soil = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] == runout::sph::ParticleKind::wall) continue;
    const Vec3& x0 = start[p.id[i]];
    double squared = 0.0;
    for (int d = 0; d < 3; ++d) {
      squared += (p.position[i][d] - x0[d]) * (p.position[i][d] - x0[d]);
      moved[d] += p.mass[i] * (p.position[i][d] - x0[d]);
    }
    run.largest_displacement = std::max(run.largest_displacement, std::sqrt(squared));
    mass += p.mass[i];
    const double mean = p.stress[i].trace() / 3.0;
    ratio += mean < 0.0 ? p.pore_pressure[i] / mean : 0.0;
    ++soil;
  }
  run.centre_displacement = std::sqrt(moved[0] * moved[0] + moved[1] * moved[1] + moved[2] * moved[2]) / mass;
  run.mean_final_pore_ratio = ratio / soil;
  run.final_kinetic_energy = solver.status().kinetic_energy;
  run.status = solver.status();
  return run;
}

void report(const char* name, const SlopeRun& run) {
  std::cout << name << ": L_M " << run.largest_displacement << " m, centre of mass moved " << run.centre_displacement
            << " m, peak E_k " << run.peak_kinetic_energy << " J, final E_k " << run.final_kinetic_energy << " J, mean u_f/sigma_t "
            << run.mean_final_pore_ratio << ", " << run.status.steps << " steps, terrain corrections " << run.status.terrain_corrections
            << ", violations " << run.status.terrain_violations << ", departed " << run.status.departed << "\n";
}

constexpr double kDuration = 12.0;  // [s] the loose mass is at rest by then (E_k ~ 5 J of a 3e5 J peak)

TEST(DilatancySlope, LooseMassRunsOutDenseMassStops) {
  const SlopeRun loose = release(0.57, kDuration);
  report("loose m0 = 0.57", loose);
  const SlopeRun dense = release(0.66, kDuration);
  report("dense m0 = 0.66", dense);
  std::cout << "runout ratio loose / dense (L_M): " << loose.largest_displacement / dense.largest_displacement << "\n";
  EXPECT_EQ(loose.status.terrain_violations, 0u);
  EXPECT_EQ(dense.status.terrain_violations, 0u);
  EXPECT_GT(loose.largest_displacement, 3.0 * dense.largest_displacement);
  EXPECT_GT(loose.mean_final_pore_ratio, dense.mean_final_pore_ratio) << "the loose mass's pore pressure must stay higher";
}

// The paper's ablations (its Fig. 5c, 5d; without excess pore pressure its L_M falls by 15%,
// from over 960 to 820 m) on the loose mass: without dilatancy the pore
// pressure stays hydrostatic, without excess pore pressure it cannot rise; either way the mass
// keeps more basal and internal resistance than the full model's and runs out less far.
TEST(DilatancySlope, AblationsRunOutLessThanTheFullModel) {
  const SlopeRun full = release(0.57, kDuration);
  const SlopeRun no_dilatancy = release(0.57, kDuration, false, true);
  report("loose, no dilatancy", no_dilatancy);
  const SlopeRun no_excess = release(0.57, kDuration, true, false);
  report("loose, no excess pore pressure", no_excess);
  std::cout << "L_M full / no dilatancy / no excess pore pressure: " << full.largest_displacement << " / "
            << no_dilatancy.largest_displacement << " / " << no_excess.largest_displacement << " m\n";
  EXPECT_GT(full.largest_displacement, no_dilatancy.largest_displacement);
  EXPECT_GT(full.largest_displacement, no_excess.largest_displacement);
}

}  // namespace
