// The fill stage's initial state against the solver's own discretisation: the SPH divergence
// of the geostatic stress, sum_j m_j (sigma_i / rho_i^2 + sigma_j / rho_j^2) grad_i W_ij,
// balances gravity at interior particles of a flat layer ("the SPH divergence of the
// initial stress balances rho g in the interior").
//
// The bound: for a stress linear in z the symmetric sum reproduces d(sigma_zz)/dz / rho times
// the kernel's first moment on the lattice, which for the cubic spline at h = 1.3 dx in 3D is
// 1 - 6.5e-3 (docs/sph.md); so the balance holds to within 1%.

#include <gtest/gtest.h>

#include <cmath>

#include "runout/io/terrain_file.hpp"
#include "runout/sph/cell_list.hpp"
#include "runout/sph/kernels.hpp"
#include "stage_run.hpp"
#include "support.hpp"

namespace {

TEST(FillSphBalance, DivergenceOfTheInitialStressBalancesGravity) {
  constexpr double kX0 = 500000.0, kY0 = 4000000.0, kG = 9.81, kDx = 2.0;
  const auto folder = runout::test::temp_path("fill_sph_balance");
  const auto mesh = runout::test::grid_mesh(0.0, 0.0, 10, 10, 10.0, [](double, double) { return 50.0; }, {kX0, kY0, 0.0}, 32633);
  runout::io::write_terrain_hdf5(folder / "terrain.h5", mesh, "test");
  runout::io::GridGeometry grid;
  grid.columns = grid.rows = 100;
  grid.cell_width = grid.cell_height = 1.0;
  grid.origin_x = kX0;
  grid.origin_y = kY0 + 100.0;
  runout::test::write_test_geotiff(folder / "thickness.tif", grid, 32633, [](double, double) { return 30.0; });
  const auto run = runout::test::run_fill({{"terrain", (folder / "terrain.h5").string()},
                                           {"thickness", (folder / "thickness.tif").string()},
                                           {"dx_m", kDx}},
                                          folder / "out");
  const auto& p = run.particles;
  using Kernel = runout::sph::CubicSpline<3>;
  const double h = 1.3 * kDx, support = Kernel::kSupport * h;
  runout::sph::CellList cells;
  cells.build(p.position, support);
  runout::sph::NeighbourLists lists;
  cells.neighbour_lists(p.position, support, lists);
  double worst = 0.0;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& x = p.position[i];
    // Interior: a kernel support away from the layer's sides, base (50 m) and top (80 m).
    if (x[0] < 10 + support || x[0] > 90 - support || x[1] < 10 + support || x[1] > 90 - support || x[2] < 50 + support ||
        x[2] > 80 - support)
      continue;
    double divergence_z = 0.0;  // (div sigma)_z / rho_i
    for (std::uint32_t k = lists.start[i]; k < lists.start[i + 1]; ++k) {
      const std::uint32_t j = lists.neighbours[k];
      const double rij[3] = {x[0] - p.position[j][0], x[1] - p.position[j][1], x[2] - p.position[j][2]};
      const double r = std::sqrt(rij[0] * rij[0] + rij[1] * rij[1] + rij[2] * rij[2]);
      const double factor = Kernel::derivative(r, h) / r;
      // Row z of (sigma_i / rho_i^2 + sigma_j / rho_j^2) grad W; stress is Voigt xx yy zz xy yz zx.
      const auto& si = p.stress[i];
      const auto& sj = p.stress[j];
      const double ri2 = p.density[i] * p.density[i], rj2 = p.density[j] * p.density[j];
      const double zx = si[5] / ri2 + sj[5] / rj2, zy = si[4] / ri2 + sj[4] / rj2, zz = si[2] / ri2 + sj[2] / rj2;
      divergence_z += p.mass[j] * factor * (zx * rij[0] + zy * rij[1] + zz * rij[2]);
    }
    // Static balance: div(sigma) / rho + g = 0, i.e. divergence_z = +9.81.
    worst = std::max(worst, std::abs(divergence_z - kG) / kG);
    ++checked;
  }
  std::cout << "SPH divergence of the fill's initial stress: " << checked << " interior particles, worst imbalance "
            << 100.0 * worst << "% of g\n";
  EXPECT_GT(checked, 500u);
  EXPECT_LT(worst, 0.01);
}

}  // namespace
