// SPH solver: collapse of a water column of width a and height 2a (n^2 = 2) on a dry bed;
// the surge front Z = z/a against T = t sqrt(2 g / a) of Martin & Moyce (1952, Fig. 3) and
// Koshizuka & Oka (1996), data/martin-moyce-1952-dambreak/ (validation case 3 of docs/sph.md).
//
// The product is 3D, so the 2D experiment is a slab four particles thick between free-slip
// walls. Resolution a / dx = 10; the tank is 15 a long so the front never reaches its end.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "runout/material/newtonian_fluid.hpp"
#include "runout/sph/solver.hpp"
#include "support.hpp"

namespace {

struct Series {
  std::vector<double> time, front;  // T, Z
};

Series read_series(const std::string& file) {
  std::ifstream stream(runout::test::data_path("martin-moyce-1952-dambreak/" + file));
  Series series;
  std::string line;
  while (std::getline(stream, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;
    std::stringstream fields(line);
    std::string t, z;
    std::getline(fields, t, ',');
    std::getline(fields, z, ',');
    series.time.push_back(std::stod(t));
    series.front.push_back(std::stod(z));
  }
  return series;
}

/// Linear interpolation of the simulated front at T.
double front_at(const Series& simulated, double time) {
  for (std::size_t k = 1; k < simulated.time.size(); ++k)
    if (simulated.time[k] >= time) {
      const double t = (time - simulated.time[k - 1]) / (simulated.time[k] - simulated.time[k - 1]);
      return simulated.front[k - 1] + t * (simulated.front[k] - simulated.front[k - 1]);
    }
  return simulated.front.back();
}

/// Mean relative error |Z_sim - Z_exp| / Z_exp over the measured points with T in [T_min, T_max].
double mean_relative_error(const Series& simulated, const Series& measured, double t_min, double t_max, int& points) {
  double sum = 0.0;
  points = 0;
  for (std::size_t k = 0; k < measured.time.size(); ++k) {
    if (measured.time[k] < t_min || measured.time[k] > t_max) continue;
    sum += std::abs(front_at(simulated, measured.time[k]) - measured.front[k]) / measured.front[k];
    ++points;
  }
  return sum / points;
}

TEST(SphDamBreak, SurgeFrontFollowsMartinMoyceAndKoshizukaOka) {
  constexpr double a = 0.2, kG = 9.81, kRho = 1000.0;
  constexpr int resolution = 10;  // a / dx
  constexpr double dx = a / resolution;
  constexpr int thickness = 4, layers = 3;
  constexpr double tank = 15.0 * a;
  const double sound = 10.0 * std::sqrt(2.0 * kG * 2.0 * a);  // 10 x the largest speed sqrt(2 g 2a)
  const runout::material::NewtonianFluid water(kRho, sound, 1e-3, 7.0);
  runout::sph::Particles particles;
  for (int k = 0; k < 2 * resolution; ++k)
    for (int j = 0; j < thickness; ++j)
      for (int i = 0; i < resolution; ++i) {
        const runout::sph::Vec3 x = {(i + 0.5) * dx, (j + 0.5) * dx, (k + 0.5) * dx};
        const double pressure = kRho * kG * (2.0 * a - x[2]);
        const double density = kRho * std::pow(1.0 + pressure * 7.0 / (kRho * sound * sound), 1.0 / 7.0);
        particles.add_soil(x, density * dx * dx * dx, density, -pressure * runout::material::Matrix3::Identity(), 0);
      }
  const std::vector<runout::sph::PlaneWall> walls = {{{0, 0, 0}, {0, 0, 1}, true},
                                                     {{0, 0, 0}, {1, 0, 0}, true},
                                                     {{tank, 0, 0}, {-1, 0, 0}, true},
                                                     {{0, 0, 0}, {0, 1, 0}, true},
                                                     {{0, thickness * dx, 0}, {0, -1, 0}, true}};
  // Wall particles: the side walls reach above the column near it, above the surge (< a) beyond.
  const int length = static_cast<int>(std::round(tank / dx));
  for (int i = -layers; i < length + layers; ++i) {
    const int top = i < 2 * resolution ? 2 * resolution + layers : resolution;
    for (int k = -layers; k < top; ++k)
      for (int j = -layers; j < thickness + layers; ++j) {
        if (i >= 0 && i < length && j >= 0 && j < thickness && k >= 0) continue;
        const std::uint32_t wall = k < 0 ? 0 : i < 0 ? 1 : i >= length ? 2 : j < 0 ? 3 : 4;
        particles.add_wall({(i + 0.5) * dx, (j + 0.5) * dx, (k + 0.5) * dx}, kRho * dx * dx * dx, kRho, wall);
      }
  }
  runout::sph::SolverSettings settings;
  settings.smoothing_length = 1.3 * dx;
  settings.kernel = runout::sph::KernelType::cubic_spline;
  settings.viscosity = 1e-3;
  settings.density_diffusion = 0.1;
  runout::sph::Solver solver(std::move(particles), {&water}, walls, settings);

  const double time_scale = std::sqrt(2.0 * kG / a);  // T = t sqrt(2g/a)
  Series simulated;
  for (double T = 0.0; T <= 9.3; T += 0.1) {
    solver.advance_to(T / time_scale);
    double front = 0.0;
    const auto& p = solver.particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == runout::sph::ParticleKind::soil) front = std::max(front, p.position[i][0] + 0.5 * dx);
    simulated.time.push_back(T);
    simulated.front.push_back(front / a);
  }
  int points_mm = 0, points_ko = 0;
  const Series mm = read_series("martin_moyce_1952_n2_2_a2.25in_pysph.csv");
  const Series ko = read_series("koshizuka_oka_1996_pysph.csv");
  const double error_mm = mean_relative_error(simulated, mm, 0.0, 9.3, points_mm);
  const double error_ko = mean_relative_error(simulated, ko, 0.3, 9.3, points_ko);
  std::cout << "dam break a/dx = " << resolution << ": Z(T=1) " << front_at(simulated, 1.0) << ", Z(T=3) " << front_at(simulated, 3.0)
            << ", Z(T=6) " << front_at(simulated, 6.0) << "; mean relative error " << 100 * error_mm << "% against Martin & Moyce ("
            << points_mm << " points), " << 100 * error_ko << "% against Koshizuka & Oka (" << points_ko << " points); "
            << solver.status().steps << " steps, wall corrections " << solver.status().wall_corrections << "\n";
  EXPECT_LE(error_mm, 0.10);
  EXPECT_LE(error_ko, 0.10);
  // Not asserted, reported: the one-particle-thick front sinks onto the bed, where the hard
  // guard puts particle centres back on the plane (depths of ~1e-6 m; docs/sph.md).
}

}  // namespace
