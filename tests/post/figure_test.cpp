// The pictures of post: hillshade against its closed form, ticks, the TIN sampled on
// a grid, and PNG files read back with Cairo's own reader showing what the map promises.

#include <cairo.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "runout/io/relief.hpp"
#include "runout/post/deposit.hpp"
#include "runout/post/figure.hpp"
#include "support.hpp"

namespace {

using runout::io::GridGeometry;

GridGeometry square_grid(int cells, double cell) {
  GridGeometry grid;
  grid.columns = grid.rows = cells;
  grid.cell_width = grid.cell_height = cell;
  grid.origin_x = 500000.0;
  grid.origin_y = 2500000.0;
  return grid;
}

// GDAL's hillshade (gdaldem) with light from azimuth 315 deg, altitude 45 deg: a flat cell is
// lit sin 45 deg; a plane z = a x has normal (-a, 0, 1)/sqrt(1 + a^2), lit
// (a cos45 sin45 + sin45)/sqrt(1 + a^2). GDAL writes bytes 1 + 254 cos: half a step of 1/254.
// Edges are extrapolated (-compute_edges), exactly for a plane except at the four corner cells,
// where GDAL's extrapolation is off by up to 0.2 on these planes (measured): they are left out.
TEST(Hillshade, MatchesTheClosedFormOnPlanes) {
  const double half_step = 0.5 / 254.0 + 1e-12;
  const GridGeometry grid = square_grid(8, 5.0);
  for (const double a : {0.0, 0.3, -0.7, 2.0}) {
    std::vector<double> z(grid.cell_count());
    for (int r = 0; r < grid.rows; ++r)
      for (int c = 0; c < grid.columns; ++c) z[grid.index(c, r)] = 100.0 + a * grid.centre_x(c);
    const auto shade = runout::io::hillshade(grid, z);
    const double s45 = std::sin(std::numbers::pi / 4);
    const double expected = std::max(0.0, (a * s45 * s45 + s45) / std::sqrt(1 + a * a));
    for (int r = 0; r < grid.rows; ++r)
      for (int c = 0; c < grid.columns; ++c) {
        const bool corner = (r == 0 || r == grid.rows - 1) && (c == 0 || c == grid.columns - 1);
        if (!corner) {
          EXPECT_NEAR(shade[grid.index(c, r)], expected, half_step) << "a = " << a << ", cell " << c << ", " << r;
        }
      }
  }
  // A plane rising to the north-west faces away from the light: normal (1, -1, 1)/sqrt3 ... dark side.
  std::vector<double> z(grid.cell_count());
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) z[grid.index(c, r)] = -5.0 * grid.centre_x(c) + 5.0 * grid.centre_y(r);
  for (const double s : runout::io::hillshade(grid, z)) EXPECT_EQ(s, 0.0);
}

// GDAL's contours of a cone z = r (1 m cells): the 10 m line is the circle of radius 10 m about
// the apex, closed, within the linear interpolation's error between cell centres (h^2 / 8R,
// about 0.0125 m; 0.03 m allowed).
TEST(ContourLines, AConesContourIsACircle) {
  const GridGeometry grid = square_grid(41, 1.0);
  const double cx = grid.centre_x(20), cy = grid.centre_y(20);
  std::vector<double> z(grid.cell_count());
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) z[grid.index(c, r)] = std::hypot(grid.centre_x(c) - cx, grid.centre_y(r) - cy);
  const auto lines = runout::io::contour_lines(grid, z, {10.0});
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].level, 10.0);
  ASSERT_GT(lines[0].points.size(), 40u);
  EXPECT_EQ(lines[0].points.front(), lines[0].points.back()) << "closed";
  for (const auto& p : lines[0].points) EXPECT_NEAR(std::hypot(p[0] - cx, p[1] - cy), 10.0, 0.03);
  EXPECT_EQ(runout::post::contour_levels(z, 4), (std::vector<double>{0, 10, 20}));
}

TEST(NiceTicks, StepsAreOneTwoOrFiveTimesAPowerOfTen) {
  EXPECT_EQ(runout::post::nice_ticks(0.0, 10.0, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  EXPECT_EQ(runout::post::nice_ticks(348020.0, 349130.0, 5), (std::vector<double>{348200, 348400, 348600, 348800, 349000}));
  const auto small = runout::post::nice_ticks(0.5, 17.3, 5);
  EXPECT_DOUBLE_EQ(small.front(), 5.0);
  EXPECT_DOUBLE_EQ(small.back(), 15.0);
}

// Two triangles of the plane z = 10 + 0.2 x - 0.1 y: every covered centre is exact, the rest NaN.
TEST(TerrainElevation, SamplesTheTinExactlyOnAPlane) {
  runout::TriangleMesh mesh;
  mesh.origin = {500000.0, 2499900.0, 0.0};
  const auto plane = [](double x, double y) { return 10.0 + 0.2 * x - 0.1 * y; };
  for (const auto& [x, y] : std::vector<std::array<double, 2>>{{0, 0}, {60, 0}, {60, 60}, {0, 60}}) mesh.vertices.push_back({x, y, plane(x, y)});
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  const GridGeometry grid = square_grid(20, 5.0);  // 100 m x 100 m from (500000, 2499900)
  const auto elevation = runout::post::terrain_elevation(mesh, grid);
  std::size_t covered = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      const double x = grid.centre_x(c) - mesh.origin[0], y = grid.centre_y(r) - mesh.origin[1];
      const double z = elevation[grid.index(c, r)];
      if (x < 60 && y < 60) {
        ++covered;
        EXPECT_NEAR(z, plane(x, y), 1e-9);
      } else {
        EXPECT_TRUE(std::isnan(z)) << x << " " << y;
      }
    }
  EXPECT_EQ(covered, 144u);
}

TEST(RingsOfWkt, ReadsPolygonsWithHoles) {
  const auto rings = runout::io::rings_of_polygon_wkt("MULTIPOLYGON(((0 0,10 0,10 10,0 10,0 0),(2 2,3 2,3 3,2 2)),((20 0,30 0,30 5,20 0)))");
  ASSERT_EQ(rings.size(), 3u);
  EXPECT_EQ(rings[0].size(), 5u);
  EXPECT_EQ(rings[1][1], (std::array<double, 2>{3, 2}));
  EXPECT_TRUE(runout::io::rings_of_polygon_wkt("").empty());
  EXPECT_THROW(runout::io::rings_of_polygon_wkt("POLYGON((0 0"), std::invalid_argument);
}

struct Png {
  int width = 0, height = 0;
  std::vector<std::uint32_t> pixels;
  std::uint32_t at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * width + x] & 0xFFFFFF; }
};

Png read_png(const std::filesystem::path& path) {
  cairo_surface_t* surface = cairo_image_surface_create_from_png(path.c_str());
  Png png;
  if (cairo_surface_status(surface) == CAIRO_STATUS_SUCCESS) {
    png.width = cairo_image_surface_get_width(surface);
    png.height = cairo_image_surface_get_height(surface);
    const int stride = cairo_image_surface_get_stride(surface);
    const unsigned char* data = cairo_image_surface_get_data(surface);
    for (int y = 0; y < png.height; ++y)
      for (int x = 0; x < png.width; ++x) png.pixels.push_back(reinterpret_cast<const std::uint32_t*>(data + y * stride)[x]);
  }
  cairo_surface_destroy(surface);
  return png;
}

// A square deposit 40 m across, 1 to 9 m thick from west to east, on a north-facing slope:
// the map is a PNG of the asked width, its thickest cells carry the top of the colour scale
// (viridis yellow over the hillshade) east of its thinnest, and the outline is black.
TEST(DepositMap, ShowsTheDepositInTheColoursOfItsLegend) {
  const auto folder = runout::test::temp_path("figure_map");
  runout::post::DepositMap map;
  map.title = "test";
  map.crs_name = "WGS 84 / UTM zone 49N";
  map.terrain_grid = square_grid(100, 2.0);
  map.elevation.resize(map.terrain_grid.cell_count());
  for (int r = 0; r < 100; ++r)
    for (int c = 0; c < 100; ++c) map.elevation[map.terrain_grid.index(c, r)] = 50.0 + 0.3 * map.terrain_grid.centre_y(r);
  map.thickness_grid = square_grid(50, 4.0);
  map.thickness.assign(map.thickness_grid.cell_count(), 0.0);
  for (int r = 20; r < 30; ++r)
    for (int c = 20; c < 30; ++c) map.thickness[map.thickness_grid.index(c, r)] = 1.0 + 8.0 * (c - 20) / 9.0;
  map.threshold_m = 0.5;
  map.simulated_outline = runout::io::rings_of_polygon_wkt("POLYGON((500080 2499920,500120 2499920,500120 2499880,500080 2499880,500080 2499920))");
  const int width = 1200;
  runout::post::write_deposit_map_png(folder / "map.png", map, width);
  const Png png = read_png(folder / "map.png");
  ASSERT_EQ(png.width, width);
  ASSERT_GT(png.height, 700);
  // Find the map's frame from the outline: the middle row of the deposit in pixels.
  const double left = 100, scale = (width - 100.0 - 230.0) / 200.0;
  const int y = static_cast<int>(64 + 100 * scale);
  const auto channel = [](std::uint32_t rgb, int shift) { return static_cast<int>((rgb >> shift) & 0xFF); };
  const std::uint32_t thick = png.at(static_cast<int>(left + 117 * scale), y), thin = png.at(static_cast<int>(left + 83 * scale), y);
  EXPECT_GT(channel(thick, 16), 170) << "red of the thick end (viridis top is yellow)";
  EXPECT_GT(channel(thick, 8), 170) << "green of the thick end";
  EXPECT_LT(channel(thick, 0), 110) << "blue of the thick end";
  EXPECT_LT(channel(thin, 8), 100) << "the thin end is dark violet";
  EXPECT_GT(channel(thin, 0), channel(thin, 8));
  EXPECT_EQ(png.at(static_cast<int>(left + 80 * scale), y), 0u) << "the outline is black";
}

TEST(LinePlot, DrawsTheCurveWithinItsAxes) {
  const auto folder = runout::test::temp_path("figure_plot");
  runout::post::LinePlot plot;
  plot.title = "E_k";
  plot.x_label = "time [s]";
  plot.y_label = "E_k [J]";
  runout::post::PlotSeries series;
  for (int k = 0; k <= 100; ++k) {
    series.x.push_back(k);
    series.y.push_back(1e12 * std::sin(std::numbers::pi * k / 100.0));
  }
  plot.series.push_back(series);
  runout::post::write_line_plot_png(folder / "plot.png", plot, 800, 500);
  const Png png = read_png(folder / "plot.png");
  ASSERT_EQ(png.width, 800);
  ASSERT_EQ(png.height, 500);
  std::size_t blue = 0;  // the first series' colour (0, 0.45, 0.70)
  for (const std::uint32_t p : png.pixels)
    if (((p >> 16) & 0xFF) < 40 && ((p >> 8) & 0xFF) > 90 && ((p >> 8) & 0xFF) < 140 && (p & 0xFF) > 150) ++blue;
  EXPECT_GT(blue, 800u) << "a curve about 1000 px long, 2 px wide";
  plot.series[0].y.assign(101, std::nan(""));
  EXPECT_THROW(runout::post::write_line_plot_png(folder / "nothing.png", plot), std::invalid_argument);
}

// On a logarithmic axis an exponential, y = 10^(x / 10) over ten decades, is a straight line;
// on the linear axis it is an elbow. The line is judged by the largest distance of the curve's
// pixels from their least-squares line.
TEST(LinePlot, LogarithmicAxisStraightensAnExponential) {
  const auto folder = runout::test::temp_path("figure_log_plot");
  runout::post::LinePlot plot;
  plot.title = "peak E_k";
  runout::post::PlotSeries series;
  for (int k = 0; k <= 100; ++k) {
    series.x.push_back(k);
    series.y.push_back(std::pow(10.0, k / 10.0));
  }
  plot.series.push_back(series);
  const auto largest_residual = [&](bool log_y) {
    plot.log_y = log_y;
    plot.y_from_zero = !log_y;
    runout::post::write_line_plot_png(folder / "plot.png", plot, 800, 500);
    const Png png = read_png(folder / "plot.png");
    std::vector<std::array<double, 2>> points;
    for (int y = 0; y < png.height; ++y)
      for (int x = 0; x < png.width; ++x) {
        const std::uint32_t p = png.at(x, y);
        if (((p >> 16) & 0xFF) < 40 && ((p >> 8) & 0xFF) > 90 && ((p >> 8) & 0xFF) < 140 && (p & 0xFF) > 150) points.push_back({double(x), double(y)});
      }
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const auto& [x, y] : points) sx += x, sy += y, sxx += x * x, sxy += x * y;
    const double n = static_cast<double>(points.size());
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), intercept = (sy - slope * sx) / n;
    double worst = 0;
    for (const auto& [x, y] : points) worst = std::max(worst, std::abs(y - intercept - slope * x) / std::sqrt(1 + slope * slope));
    return worst;
  };
  EXPECT_LT(largest_residual(true), 3.0) << "px from a straight line";
  EXPECT_GT(largest_residual(false), 50.0) << "px: the linear axis bends the curve";
}

}  // namespace
