// The route grid and its search (planning/global_route.hpp): fed with what a
// local map's columns would report, checked against the geometry itself.

#include "planner_core/planning/global_route.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace sf::planning {
namespace {

using Columns = std::vector<perception::LocalMap::ColumnSummary>;
constexpr double kZ0 = 0.15, kSlice = 0.3;  // the local map's: floor at 0.15 m, 3 voxels of 0.1 m

// What a 0.1 m local map would report over `region` (x, y): every column seen
// in every slice, occupied where a box stands (from the floor to its top).
Columns seeRegion(const geometry::Aabb& region, const std::vector<geometry::Aabb>& boxes) {
  Columns out;
  for (double x = region.min.x() + 0.05; x < region.max.x(); x += 0.1)
    for (double y = region.min.y() + 0.05; y < region.max.y(); y += 0.1) {
      perception::LocalMap::ColumnSummary c;
      c.center_m = {x, y};
      c.seen = 0x07ff;  // 11 slices, to 3.45 m
      for (const auto& b : boxes) {
        if (x < b.min.x() || x > b.max.x() || y < b.min.y() || y > b.max.y()) continue;
        for (int k = 0; k < 11; ++k) {
          const double lo = kZ0 + k * kSlice, hi = lo + kSlice;
          if (hi > b.min.z() && lo < b.max.z()) c.occupied |= static_cast<std::uint16_t>(1u << k);
        }
      }
      out.push_back(c);
    }
  return out;
}

const geometry::Aabb kHall{Eigen::Vector3d(0, -5, 0), Eigen::Vector3d(16, 5, 3)};
const geometry::Aabb kWall{Eigen::Vector3d(8, -3, 0), Eigen::Vector3d(8.3, 3, 3)};
const HeightBand kFlight{0.9, 1.5};

double length(const Route& r) {
  double l = 0;
  for (std::size_t i = 1; i < r.points.size(); ++i) l += (r.points[i] - r.points[i - 1]).norm();
  return l;
}

// The smallest distance from the route (sampled every 5 cm) to the box.
double closest(const Route& r, const geometry::Aabb& box) {
  double d = 1e9;
  for (std::size_t i = 1; i < r.points.size(); ++i) {
    const Eigen::Vector2d a = r.points[i - 1], b = r.points[i];
    for (double s = 0; s <= 1.0; s += 0.05 / std::max((b - a).norm(), 0.05)) {
      const Eigen::Vector2d p = a + s * (b - a);
      d = std::min(d, geometry::distance(box, Eigen::Vector3d(p.x(), p.y(), 1.2)));
    }
  }
  return d;
}

TEST(RouteGrid, UnknownSpaceIsFreeTheRouteIsTheStraightLine) {
  RouteGrid grid(kHall);
  const Route r = grid.route({1, 0}, {14, 0}, kFlight, 0.45);
  ASSERT_TRUE(r);
  EXPECT_EQ(r.points.size(), 2u);
  EXPECT_NEAR(length(r), 13.0, 1e-9);
}

TEST(RouteGrid, GoesAroundALongWallKeepingClearOfIt) {
  RouteGrid grid(kHall);
  grid.update(seeRegion(kHall, {kWall}), kZ0, kSlice);
  const double c = 0.45;
  const Route r = grid.route({1, 0}, {14, 0}, kFlight, c);
  ASSERT_TRUE(r);
  // Around an end of the wall: the shortest way with clearance c passes its
  // corners at (8, 3 + c) and (8.3, 3 + c) (or the mirror image).
  const double shortest = std::hypot(7.0, 3.0 + c) + 0.3 + std::hypot(5.7, 3.0 + c);
  EXPECT_GT(length(r), 0.98 * shortest);
  EXPECT_LT(length(r), 1.25 * shortest) << "the route keeps a metre from walls where there is room";
  // Clear of the wall: the clearance less the half cell a wall cell may stick out.
  EXPECT_GE(closest(r, kWall), c - 0.5 * grid.resolution() - 1e-9);
  bool beyond_the_end = false;
  for (const auto& p : r.points) beyond_the_end |= std::abs(p.y()) > 3.0 + c - 0.1;
  EXPECT_TRUE(beyond_the_end);
}

TEST(RouteGrid, TheLookAheadIsSeenInAStraightLineAndLeadsAroundTheWall) {
  RouteGrid grid(kHall);
  grid.update(seeRegion(kHall, {kWall}), kZ0, kSlice);
  const double c = 0.45;
  const Route r = grid.route({1, 0}, {14, 0}, kFlight, c);
  ASSERT_TRUE(r);
  // From several places in front of the wall: the point handed to the local
  // planner is reachable in a straight line clear of the wall, and it is not
  // the goal itself (which is behind the wall).
  for (const Eigen::Vector2d from : {Eigen::Vector2d(1, 0), Eigen::Vector2d(5, 0.5),
                                     Eigen::Vector2d(7.2, 0), Eigen::Vector2d(7.2, -2.5)}) {
    SCOPED_TRACE(testing::Message() << "from " << from.transpose());
    const Route here = grid.route(from, {14, 0}, kFlight, c);
    ASSERT_TRUE(here);
    const Eigen::Vector2d p = grid.lookAhead(here, from, 7.0, c);
    EXPECT_LE((p - from).norm(), 7.0 + 1e-9);
    EXPECT_GT((p - from).norm(), 1.0) << "progress";
    for (double s = 0; s <= 1.0; s += 0.01) {
      const Eigen::Vector2d q = from + s * (p - from);
      EXPECT_GT(geometry::distance(kWall, Eigen::Vector3d(q.x(), q.y(), 1.2)), 0.2)
          << "the straight line to the look-ahead point crosses the wall at s = " << s;
    }
  }
  // Past the wall's end, the goal itself is in sight.
  const Route past = grid.route({9.5, 3.8}, {14, 0}, kFlight, c);
  ASSERT_TRUE(past);
  EXPECT_LT((grid.lookAhead(past, {9.5, 3.8}, 7.0, c) - Eigen::Vector2d(14, 0)).norm(), 1e-9);
}

TEST(RouteGrid, AGapNarrowerThanTheVehicleIsNoWay) {
  // A cross wall over the whole hall with an opening on the line; the
  // vehicle needs twice the clearance.
  for (const double gap : {0.6, 1.3}) {
    SCOPED_TRACE(testing::Message() << "gap " << gap);
    RouteGrid grid(kHall);
    grid.update(seeRegion(kHall, {{Eigen::Vector3d(8, -5, 0), Eigen::Vector3d(8.2, -gap / 2, 3)},
                                  {Eigen::Vector3d(8, gap / 2, 0), Eigen::Vector3d(8.2, 5, 3)}}),
                kZ0, kSlice);
    const Route r = grid.route({1, 0}, {14, 0}, kFlight, 0.45);
    EXPECT_EQ(static_cast<bool>(r), gap > 2 * 0.45);
    if (r) {
      EXPECT_LT(length(r), 13.0 * 1.05) << "straight through the opening";
    }
  }
}

TEST(RouteGrid, AnEnclosedGoalHasNoRoute) {
  RouteGrid grid(kHall);
  const std::vector<geometry::Aabb> box = {
      {Eigen::Vector3d(11, -2, 0), Eigen::Vector3d(15, -1.8, 3)},
      {Eigen::Vector3d(11, 1.8, 0), Eigen::Vector3d(15, 2, 3)},
      {Eigen::Vector3d(11, -2, 0), Eigen::Vector3d(11.2, 2, 3)},
      {Eigen::Vector3d(14.8, -2, 0), Eigen::Vector3d(15, 2, 3)}};
  grid.update(seeRegion(kHall, box), kZ0, kSlice);
  EXPECT_FALSE(grid.route({1, 0}, {13, 0}, kFlight, 0.45));
  EXPECT_TRUE(grid.route({1, 0}, {13, 3.5}, kFlight, 0.45)) << "outside the box is reachable";
}

TEST(RouteGrid, RemembersWhatLeftTheWindowAndForgetsWhatWasSeenGone) {
  RouteGrid grid(kHall);
  grid.update(seeRegion(kHall, {kWall}), kZ0, kSlice);
  // A later window that does not reach the wall says nothing about it.
  grid.update(seeRegion({Eigen::Vector3d(0, -5, 0), Eigen::Vector3d(6, 5, 3)}, {}), kZ0, kSlice);
  EXPECT_TRUE(grid.blocked({8.1, 0}, kFlight));
  // One that sees the place free again clears it (something that stood there left).
  grid.update(seeRegion({Eigen::Vector3d(7, -5, 0), Eigen::Vector3d(10, 5, 3)}, {}), kZ0, kSlice);
  EXPECT_FALSE(grid.blocked({8.1, 0}, kFlight));
  EXPECT_EQ(grid.route({1, 0}, {14, 0}, kFlight, 0.45).points.size(), 2u);
}

TEST(RouteGrid, OnlyTheFlightHeightsBlock) {
  RouteGrid grid(kHall);
  // A beam overhead (2.4-3 m) and a low bench (to 0.5 m) across the whole hall.
  grid.update(seeRegion(kHall, {{Eigen::Vector3d(8, -5, 2.4), Eigen::Vector3d(8.3, 5, 3)},
                                {Eigen::Vector3d(5, -5, 0), Eigen::Vector3d(5.5, 5, 0.5)}}),
              kZ0, kSlice);
  EXPECT_TRUE(grid.route({1, 0}, {14, 0}, kFlight, 0.45)) << "flown under the beam, over the bench";
  EXPECT_FALSE(grid.route({1, 0}, {14, 0}, {2.2, 2.8}, 0.45)) << "at the beam's height: no way";
}

TEST(RouteGrid, AStartBesideAWallCanLeaveIt) {
  RouteGrid grid(kHall);
  grid.update(seeRegion(kHall, {kWall}), kZ0, kSlice);
  // 0.25 m from the wall's face: closer than the clearance, but not in it.
  EXPECT_TRUE(grid.route({7.75, 0}, {1, 0}, kFlight, 0.45));
  EXPECT_TRUE(grid.route({7.75, 0}, {14, 0}, kFlight, 0.45));
}

TEST(RouteGrid, ALargeGeofenceCoarsensTheGrid) {
  const RouteGrid grid({Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1000, 1000, 10)});
  EXPECT_GT(grid.resolution(), 1.9);  // 250,000 cells at most
  EXPECT_LT(grid.resolution(), 2.1);
}

}  // namespace
}  // namespace sf::planning
