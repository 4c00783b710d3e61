#include <gtest/gtest.h>

#include "runout/terrain/polygon.hpp"

namespace {

using runout::terrain::find_crossing;
using runout::terrain::PolygonSet;
using runout::terrain::Ring;

TEST(PolygonSet, EvenOddRuleMakesInnerRingsHoles) {
  const Ring outer = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  const Ring hole = {{4, 4}, {6, 4}, {6, 6}, {4, 6}};
  const PolygonSet polygon({outer, hole});
  EXPECT_TRUE(polygon.contains(1, 1));
  EXPECT_FALSE(polygon.contains(5, 5));
  EXPECT_FALSE(polygon.contains(11, 5));
  EXPECT_DOUBLE_EQ(polygon.area(), 100.0 - 4.0);
}

TEST(PolygonSet, RasterisesCellCentresInside) {
  runout::io::GridGeometry grid;
  grid.columns = 10;
  grid.rows = 10;
  grid.origin_x = 0;
  grid.origin_y = 10;
  grid.cell_width = grid.cell_height = 1;
  // Triangle with legs 10: covers the cells whose centre (c+0.5, 9.5-r) has x + y < 10... strictly
  // below the hypotenuse x + y = 10, i.e. c + (9 - r) < 9, c < r: 45 cells.
  const PolygonSet triangle({{{0, 0}, {10, 0}, {0, 10}}});
  std::vector<std::uint8_t> mask(grid.cell_count(), 0);
  triangle.rasterise(grid, mask, 7);
  std::size_t inside = 0;
  for (int r = 0; r < grid.rows; ++r)
    for (int c = 0; c < grid.columns; ++c) {
      const bool expected = grid.centre_x(c) + grid.centre_y(r) < 10.0;
      EXPECT_EQ(mask[grid.index(c, r)] == 7, expected) << c << "," << r;
      inside += expected;
    }
  EXPECT_EQ(inside, 45u);
}

TEST(FindCrossing, SeparateAndClosedLinesDoNotCross) {
  const std::vector<std::vector<std::array<double, 2>>> lines = {
      {{0, 0}, {10, 0}, {20, 1}},
      {{0, 5}, {10, 5}, {20, 6}},
      {{30, 30}, {40, 30}, {40, 40}, {30, 40}, {30, 30}}};  // a closed contour around a hilltop
  EXPECT_FALSE(find_crossing(lines).has_value());
}

TEST(FindCrossing, FindsMutualCrossings) {
  const std::vector<std::vector<std::array<double, 2>>> lines = {{{0, 0}, {10, 0}}, {{0, 5}, {4, 5}, {6, -5}}};
  const auto crossing = find_crossing(lines);
  ASSERT_TRUE(crossing.has_value());
  EXPECT_NE(crossing->first_line, crossing->second_line);
}

TEST(FindCrossing, FindsSelfCrossingsAndTouching) {
  // A figure eight.
  EXPECT_TRUE(find_crossing({{{0, 0}, {10, 10}, {10, 0}, {0, 10}}}).has_value());
  // A line that folds back over itself.
  EXPECT_TRUE(find_crossing({{{0, 0}, {10, 0}, {5, 0}}}).has_value());
  // Two contours that touch at one point are as wrong as two that cross.
  EXPECT_TRUE(find_crossing({{{0, 0}, {10, 0}}, {{5, 0}, {5, 5}}}).has_value());
}

}  // namespace
