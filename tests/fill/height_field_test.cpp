#include <gtest/gtest.h>

#include <cmath>

#include "runout/fill/height_field.hpp"
#include "support.hpp"

namespace {

using runout::fill::RasterHeightField;
using runout::fill::TinHeightField;

runout::io::Raster plane_raster(double a, double b, double c) {
  runout::io::Raster raster;
  raster.grid.columns = 30;
  raster.grid.rows = 20;
  raster.grid.cell_width = 2.0;
  raster.grid.cell_height = 2.0;
  raster.grid.origin_x = 0.0;
  raster.grid.origin_y = 40.0;
  for (int r = 0; r < 20; ++r)
    for (int col = 0; col < 30; ++col)
      raster.values.push_back(static_cast<float>(a + b * raster.grid.centre_x(col) + c * raster.grid.centre_y(r)));
  return raster;
}

TEST(RasterHeightField, ReproducesAPlaneAndIsUndefinedOutsideTheCentres) {
  const RasterHeightField field(plane_raster(5.0, 0.25, -0.5));
  EXPECT_NEAR(field.height(10.3, 17.9), 5.0 + 0.25 * 10.3 - 0.5 * 17.9, 1e-5);
  EXPECT_NEAR(field.height(1.0, 1.0), 5.0 + 0.25 - 0.5, 1e-5);  // the south-west cell centre
  EXPECT_TRUE(std::isnan(field.height(0.5, 10.0)));             // west of the first centre
  EXPECT_TRUE(std::isnan(field.height(10.0, 39.5)));            // north of the first row
}

TEST(RasterHeightField, PositiveVolumeIsTheExactIntegralOfThePositivePart) {
  // z = x - 21 over the centres' extent x in [1, 59], y in [1, 39]: positive for x > 21, so
  // the integral is (59 - 21)^2 / 2 * 38 = 27,436 m^3; the piecewise-linear surface of a plane
  // is the plane, so the sum over triangles must be exact.
  const RasterHeightField field(plane_raster(-21.0, 1.0, 0.0));
  EXPECT_NEAR(field.positive_volume(), 38.0 * 38.0 / 2.0 * 38.0, 1e-6);
  // A plane crossing zero obliquely: clipped triangles with one or two positive corners.
  const RasterHeightField oblique(plane_raster(-30.0, 1.0, 0.5));
  double quadrature = 0.0;
  const int n = 4000;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n / 2; ++j) {
      const double x = 1.0 + 58.0 * (i + 0.5) / n, y = 1.0 + 38.0 * (j + 0.5) / (n / 2);
      quadrature += std::max(-30.0 + x + 0.5 * y, 0.0);
    }
  quadrature *= 58.0 * 38.0 / (static_cast<double>(n) * (n / 2));
  EXPECT_NEAR(oblique.positive_volume(), quadrature, 1e-4 * quadrature);
}

TEST(TinHeightField, InterpolatesTheMeshAndIsUndefinedOutside) {
  const auto mesh = runout::test::grid_mesh(10.0, 20.0, 7, 5, 3.0, [](double x, double y) { return 2.0 * x - y; },
                                            {500000.0, 4000000.0, 0.0}, 32633);
  const TinHeightField field(mesh);
  EXPECT_NEAR(field.height(15.2, 27.7), 2.0 * 15.2 - 27.7, 1e-12);
  EXPECT_NEAR(field.height(10.0, 20.0), 0.0, 1e-12);  // a corner
  EXPECT_NEAR(field.height(13.0, 23.0), 3.0, 1e-12);  // a vertex on shared edges
  EXPECT_TRUE(std::isnan(field.height(9.9, 25.0)));
  EXPECT_TRUE(std::isnan(field.height(20.0, 35.1)));
}

}  // namespace
