// Terrain-contact cost: a Drucker-Prager block of about 1e5 particles resting on a gently
// undulating terrain triangulated with about 1e4, 1e5 and 1e6 triangles (the same surface
// shape each time). Reports the share of a step spent in contact handling (guard, friction,
// push smoothing) and in the terrain's share of wall extrapolation, and the particle-steps per
// second, each triangle count in the same process one after the other.
//
//   runout_bench_contact [--side 46] [--steps 10]

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "runout/material/drucker_prager.hpp"
#include "runout/material/linear_elastic.hpp"
#include "runout/sph/solver.hpp"
#include "runout/sph/wall_particles.hpp"

namespace {

using runout::sph::Vec3;

double ground(double x, double y) { return 0.05 * std::sin(3.0 * x) * std::cos(2.0 * y) - 0.1 * x; }

}  // namespace

int main(int argc, char** argv) {
  int side = 46, steps = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--side") side = std::stoi(argv[i + 1]);
    else if (flag == "--steps") steps = std::stoi(argv[i + 1]);
    else {
      std::cerr << "runout_bench_contact: unknown flag " << flag << "\n";
      return 2;
    }
  }
  constexpr double kDx = 0.01, kRho = 2000.0;
  const double extent = side * kDx;
  const runout::material::DruckerPrager soil(runout::material::bulk_from_young(5e6, 0.3), runout::material::shear_from_young(5e6, 0.3),
                                              kRho, 30.0 * 3.141592653589793 / 180.0, 0.0);
  std::printf("| triangles (over the domain) | soil particles | terrain wall particles | particle-steps/s | contact | walls | momentum | deformation |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const int cells : {70, 224, 707}) {
    // Terrain over [-extent, 2 extent]^2, cells x cells squares of two triangles.
    std::vector<Vec3> vertices;
    std::vector<std::array<std::uint32_t, 3>> triangles;
    const double step = 3.0 * extent / cells;
    for (int r = 0; r <= cells; ++r)
      for (int c = 0; c <= cells; ++c) {
        const double x = -extent + c * step, y = -extent + r * step;
        vertices.push_back({x, y, ground(x, y)});
      }
    for (int r = 0; r < cells; ++r)
      for (int c = 0; c < cells; ++c) {
        const std::uint32_t a = r * (cells + 1) + c, b = a + 1, d = a + cells + 1, e = d + 1;
        triangles.push_back({a, b, e});
        triangles.push_back({a, e, d});
      }
    const runout::sph::Box3 domain{{-extent, -extent, -1.0}, {2.0 * extent, 2.0 * extent, 2.0 * extent}};
    const runout::sph::TerrainSurface terrain(vertices, triangles, domain);
    runout::sph::Particles particles;
    for (int k = 0; k < side; ++k)
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
          const double x = (i + 0.5) * kDx, y = (j + 0.5) * kDx;
          runout::sph::TerrainSurface::Sample surface;
          terrain.sample(x, y, surface);
          const double z = surface.height + (k + 0.5) * kDx;
          runout::material::Matrix3 stress = runout::material::Matrix3::Zero();
          stress(2, 2) = -kRho * 9.81 * (side - k - 0.5) * kDx;
          stress(0, 0) = stress(1, 1) = 0.5 * stress(2, 2);
          particles.add_soil({x, y, z}, kRho * kDx * kDx * kDx, kRho, stress, 0);
        }
    const runout::sph::Box3 bed{{-3 * kDx, -3 * kDx, -1.0}, {extent + 3 * kDx, extent + 3 * kDx, 2.0 * extent}};
    const std::size_t terrain_walls = runout::sph::add_terrain_wall_particles(particles, terrain, bed, kDx, 3, kRho);
    runout::sph::SolverSettings settings;
    settings.smoothing_length = 1.2 * kDx;
    settings.kernel = runout::sph::KernelType::cubic_spline;
    settings.particle_spacing = kDx;
    runout::sph::BasalFriction friction;
    friction.static_angle_rad = friction.weakened_angle_rad = 25.0 * 3.141592653589793 / 180.0;
    runout::sph::Solver solver(std::move(particles), {&soil}, {}, settings, runout::sph::TerrainContact(terrain, friction));
    solver.step();
    const auto warm = solver.status().timings;
    const auto start = std::chrono::steady_clock::now();
    for (int s = 0; s < steps; ++s) solver.step();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto& t = solver.status().timings;
    const double soil_count = static_cast<double>(side) * side * side;
    std::printf("| %zu (%zu) | %.0f | %zu | %.3g | %.1f%% | %.1f%% | %.1f%% | %.1f%% |\n", triangles.size(), terrain.triangle_count(),
                soil_count, terrain_walls, soil_count * steps / seconds, 100.0 * (t.contact - warm.contact) / seconds,
                100.0 * (t.walls - warm.walls) / seconds, 100.0 * (t.momentum - warm.momentum) / seconds,
                100.0 * (t.deformation - warm.deformation) / seconds);
  }
  return 0;
}
