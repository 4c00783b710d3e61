#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "runout/sph/cell_list.hpp"

namespace {

using runout::sph::CellList;
using runout::sph::NeighbourLists;
using runout::sph::Vec3;

std::vector<Vec3> random_points(std::size_t count, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> x(-3.0, 5.0), y(10.0, 12.0), z(-1.0, 0.5);
  std::vector<Vec3> points(count);
  for (auto& p : points) p = {x(random), y(random), z(random)};
  return points;
}

/// The particles within `radius` of particle i, by testing every pair (a passive particle
/// lists no other passive one), in index order.
std::vector<std::uint32_t> brute_force_neighbours(const std::vector<Vec3>& points, double radius, const std::vector<std::uint8_t>& passive,
                                                  std::size_t i) {
  std::vector<std::uint32_t> expected;
  for (std::size_t j = 0; j < points.size(); ++j) {
    if (j == i || (passive[i] && passive[j])) continue;
    const double dx = points[i][0] - points[j][0], dy = points[i][1] - points[j][1], dz = points[i][2] - points[j][2];
    if (dx * dx + dy * dy + dz * dz < radius * radius) expected.push_back(static_cast<std::uint32_t>(j));
  }
  return expected;
}

TEST(CellList, NeighboursEqualBruteForce) {
  const auto points = random_points(3000, 7);
  const double radius = 0.35;
  CellList cells;
  cells.build(points, radius);
  NeighbourLists lists;
  cells.neighbour_lists(points, radius, lists);
  ASSERT_EQ(lists.start.size(), points.size() + 1);
  std::size_t total = 0;
  const std::vector<std::uint8_t> none_passive(points.size(), 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::vector<std::uint32_t> expected = brute_force_neighbours(points, radius, none_passive, i);
    const std::vector<std::uint32_t> found(lists.neighbours.begin() + lists.start[i], lists.neighbours.begin() + lists.start[i + 1]);
    EXPECT_EQ(found, expected) << "particle " << i;
    total += expected.size();
  }
  EXPECT_EQ(lists.total(), total);
  EXPECT_GT(total, points.size());  // the test exercises real neighbourhoods
}

TEST(CellList, CellOrderIsAPermutationGroupingCells) {
  const auto points = random_points(5000, 11);
  CellList cells;
  cells.build(points, 0.5);
  auto order = cells.cell_order();
  ASSERT_EQ(order.size(), points.size());
  std::sort(order.begin(), order.end());
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
}

TEST(CellList, PassiveParticlesListOnlyActiveOnesAndCellOrderKeepsRowsSorted) {
  auto points = random_points(4000, 5);
  const double radius = 0.3;
  CellList cells;
  cells.build(points, radius);
  // In cell order, as the solver holds them (the rows then come out sorted without a sort).
  std::vector<Vec3> ordered;
  for (const auto index : cells.cell_order()) ordered.push_back(points[index]);
  points.swap(ordered);
  cells.build(points, radius);
  std::vector<std::uint8_t> passive(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) passive[i] = points[i][0] > 2.0 ? 1 : 0;  // a block of "walls"
  NeighbourLists lists;
  cells.neighbour_lists(points, radius, lists, &passive);
  std::size_t passive_pairs = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::vector<std::uint32_t> expected = brute_force_neighbours(points, radius, passive, i);
    const std::vector<std::uint32_t> found(lists.neighbours.begin() + lists.start[i], lists.neighbours.begin() + lists.start[i + 1]);
    EXPECT_EQ(found, expected) << "particle " << i;
    if (passive[i]) passive_pairs += expected.size();
  }
  EXPECT_GT(passive_pairs, 0u);  // some passive particles are within reach of active ones
}

// A box mostly empty (a few particles flung 3 km from the rest, as a flow's flying particles
// are): the grid keeps only its occupied cells (some 1e12 cells in the box), and the lists, with
// passive particles, in random and in cell order, still equal brute force.
TEST(CellList, AMostlyEmptyBoxKeepsOnlyItsOccupiedCellsAndFindsTheSameNeighbours) {
  auto points = random_points(3000, 23);
  for (std::size_t f = 0; f < 5; ++f) points[f * 7] = {3000.0 + f * 0.1, -2500.0, 1700.0};  // flung together: neighbours
  const double radius = 0.35;
  std::vector<std::uint8_t> passive(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) passive[i] = points[i][0] > 2.0 && points[i][0] < 100.0 ? 1 : 0;
  for (const bool in_cell_order : {false, true}) {
    CellList cells;
    cells.build(points, radius);
    if (in_cell_order) {
      std::vector<Vec3> ordered;
      std::vector<std::uint8_t> flags;
      for (const auto index : cells.cell_order()) {
        ordered.push_back(points[index]);
        flags.push_back(passive[index]);
      }
      points.swap(ordered);
      passive.swap(flags);
      cells.build(points, radius);
    }
    NeighbourLists lists;
    cells.neighbour_lists(points, radius, lists, &passive);
    std::size_t total = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const std::vector<std::uint32_t> expected = brute_force_neighbours(points, radius, passive, i);
      const std::vector<std::uint32_t> found(lists.neighbours.begin() + lists.start[i], lists.neighbours.begin() + lists.start[i + 1]);
      EXPECT_EQ(found, expected) << "particle " << i << (in_cell_order ? " (cell order)" : "");
      total += expected.size();
    }
    EXPECT_GT(total, points.size());
  }
}

// The rebuild rule against brute force: whenever it says the lists still hold, no pair outside
// them has come within the support; and a flow that moves together keeps its lists longer than
// the rule max |d| < skin / 2 would.
TEST(CellList, ListsStayCompleteWhileTheRebuildRuleSaysSo) {
  std::mt19937 random(17);
  const double support = 0.2, skin = 0.04, radius = support + skin;
  auto at_build = random_points(1500, 23);
  std::vector<std::uint8_t> fixed(at_build.size());
  for (std::size_t i = 0; i < fixed.size(); ++i) fixed[i] = at_build[i][2] < -0.7 ? 1 : 0;  // a floor of walls
  CellList cells;
  cells.build(at_build, radius);
  NeighbourLists lists;
  cells.neighbour_lists(at_build, radius, lists);
  std::size_t kept = 0, kept_beyond_the_usual_rule = 0;
  std::uniform_real_distribution<double> unit(-1.0, 1.0), scale(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    // A common drift (up to 0.8 skin) plus, for each particle, a step of `spread` (up to one
    // skin) in a random direction: two particles can close by up to twice the spread.
    const Vec3 drift = {0.45 * skin * unit(random), 0.45 * skin * unit(random), 0.45 * skin * unit(random)};
    const double spread = skin * scale(random);
    std::vector<Vec3> positions = at_build;
    double largest = 0.0;
    for (std::size_t i = 0; i < positions.size(); ++i) {
      if (fixed[i]) continue;
      Vec3 direction = {unit(random), unit(random), unit(random)};
      const double length = std::sqrt(direction[0] * direction[0] + direction[1] * direction[1] + direction[2] * direction[2]);
      Vec3 d;
      for (int a = 0; a < 3; ++a) d[a] = drift[a] + spread * direction[a] / length;
      for (int a = 0; a < 3; ++a) positions[i][a] += d[a];
      largest = std::max(largest, std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
    }
    if (!runout::sph::lists_still_complete(positions, at_build, fixed, skin)) continue;
    ++kept;
    if (largest >= 0.5 * skin) ++kept_beyond_the_usual_rule;
    for (std::size_t i = 0; i < positions.size(); ++i) {
      const std::vector<std::uint32_t> row(lists.neighbours.begin() + lists.start[i], lists.neighbours.begin() + lists.start[i + 1]);
      for (std::size_t j = 0; j < positions.size(); ++j) {
        if (j == i || (fixed[i] && fixed[j])) continue;
        const double dx = positions[i][0] - positions[j][0], dy = positions[i][1] - positions[j][1], dz = positions[i][2] - positions[j][2];
        if (dx * dx + dy * dy + dz * dz < support * support) {
          ASSERT_TRUE(std::binary_search(row.begin(), row.end(), static_cast<std::uint32_t>(j))) << "trial " << trial << ": pair " << i << ", " << j;
        }
      }
    }
  }
  EXPECT_GT(kept, 20u);
  EXPECT_GT(kept_beyond_the_usual_rule, 10u) << "the rule should keep lists the usual one rebuilds";
}

TEST(CellList, RejectsARadiusLargerThanTheOneBuiltFor) {
  const auto points = random_points(10, 3);
  CellList cells;
  cells.build(points, 0.5);
  NeighbourLists lists;
  EXPECT_THROW(cells.neighbour_lists(points, 0.6, lists), std::invalid_argument);
  EXPECT_THROW(cells.build(points, 0.0), std::invalid_argument);
}

}  // namespace
