// Where a person could be by now (planning/unseen_reach.hpp): what a camera
// at a known pose reached, over time, checked against a brute-force
// reachability over the same cells and against the geometry.

#include "planner_core/planning/unseen_reach.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

namespace sf::planning {
namespace {

using Columns = std::vector<perception::LocalMap::ColumnSummary>;
constexpr double kZ0 = 0.15, kSlice = 0.3, kHalfFov = 0.759;  // 87 degrees
const Eigen::Vector2d kWinMin(-6.4, -6.4), kWinMax(6.4, 6.4);

bool inBox(const Eigen::Vector2d& p, const geometry::Aabb& b) {
  return p.x() >= b.min.x() && p.x() <= b.max.x() && p.y() >= b.min.y() && p.y() <= b.max.y();
}

bool crosses(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const geometry::Aabb& box) {
  for (double s = 0; s <= 1.0; s += 0.01)
    if (inBox(a + s * (b - a), box)) return true;
  return false;
}

// What a camera at `eye` with heading `yaw` reaches in one frame: columns
// within its field of view and `range` m, not behind a box; boxes are walls.
Columns look(const Eigen::Vector2d& eye, double yaw, const std::vector<geometry::Aabb>& boxes,
             double range = 6.0) {
  Columns out;
  for (double x = kWinMin.x() + 0.05; x < kWinMax.x(); x += 0.1)
    for (double y = kWinMin.y() + 0.05; y < kWinMax.y(); y += 0.1) {
      const Eigen::Vector2d c(x, y), to = c - eye;
      if (to.norm() > range || std::abs(std::remainder(std::atan2(to.y(), to.x()) - yaw,
                                                       2 * std::numbers::pi)) > kHalfFov)
        continue;
      bool inside = false, hidden = false;
      for (const auto& b : boxes) {
        const bool in = inBox(c, b);
        inside |= in;
        hidden |= !in && crosses(eye, c, b);
      }
      if (hidden) continue;
      perception::LocalMap::ColumnSummary col;
      col.center_m = c;
      col.seen = col.recent = 0x07ff;
      col.occupied = inside ? 0x07ff : 0;
      out.push_back(col);
    }
  return out;
}

geometry::Aabb box(double x0, double y0, double x1, double y1) {
  return {Eigen::Vector3d(x0, y0, 0), Eigen::Vector3d(x1, y1, 3)};
}

TEST(UnseenReach, WhatWasNeverSeenIsPossibleAndWhatIsSeenIsNot) {
  UnseenReach r;
  const Eigen::Vector2d eye(0, 0);
  r.update(look(eye, 0.0, {}), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  EXPECT_FALSE(r.possible({3.0, 0.0}));   // in view
  EXPECT_FALSE(r.possible({3.0, 1.5}));   // in view, off the axis
  EXPECT_TRUE(r.possible({-3.0, 0.0}));   // behind
  EXPECT_TRUE(r.possible({0.0, 3.0}));    // beside
  EXPECT_TRUE(r.possible({6.3, 0.0}));    // beyond the range, at the window's border
  EXPECT_FALSE(r.possible({0.2, -0.2}));  // the vehicle's own footprint
  // From a point ahead, the nearest possible person is the edge of the view.
  const double d = r.nearest({3.0, 0.0});
  const double edge = 3.0 * std::sin(kHalfFov);  // perpendicular distance to the view's edge
  EXPECT_GT(d, edge - 0.3);
  EXPECT_LT(d, edge + 0.4);
}

TEST(UnseenReach, ASeenPlaceFillsAgainAtWalkingSpeedFromWhatWasNotSeen) {
  UnseenReachParams p;
  p.person_speed_mps = 1.5;
  UnseenReach r(p);
  const Eigen::Vector2d eye(0, 0);
  // Looked all the way round within 6 m: only beyond it could anyone be.
  r.update(look(eye, 0.0, {}), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  for (double yaw : {1.2, 2.4, 3.6, 4.8})
    r.update(look(eye, yaw, {}), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  const Eigen::Vector2d probe(-1.0, 0.0);
  const double d0 = r.nearest(probe);
  EXPECT_GT(d0, 4.6);  // 5 m to the range's edge, less the grid's steps
  EXPECT_LT(d0, 5.3);
  // Then looking ahead only: behind, it fills in at 1.5 m/s or faster, never
  // slower. In 0.1 s a walker goes 0.15 m, the grid a cell (0.2 m; 0.28 m
  // diagonally).
  for (int k = 1; k <= 20; ++k)
    r.update(look(eye, 0.0, {}), kZ0, kSlice, kWinMin, kWinMax, 0.1 * k, {}, eye);
  EXPECT_LE(r.nearest(probe), d0 - 3.0 + 0.1);
  EXPECT_GE(r.nearest(probe), d0 - 20 * 0.2 * std::sqrt(2.0) - 0.3);
  // After 5 s anyone could be there.
  for (int k = 21; k <= 50; ++k)
    r.update(look(eye, 0.0, {}), kZ0, kSlice, kWinMin, kWinMax, 0.1 * k, {}, eye);
  EXPECT_TRUE(r.possible(probe));
  EXPECT_FALSE(r.possible({3.0, 0.0}));  // still in view
}

// What a local map reports: every column ever reached (walls stay walls),
// `recent` only on those this frame reached.
class Seen {
 public:
  Columns frame(const Columns& now) {
    for (auto& [key, c] : all_) c.recent = 0;
    for (const auto& c : now) all_[key(c.center_m)] = c;
    Columns out;
    for (const auto& [k, c] : all_) out.push_back(c);
    return out;
  }
  bool wall(const Eigen::Vector2d& p) const {
    for (double dx : {-0.05, 0.05})
      for (double dy : {-0.05, 0.05}) {
        const auto it = all_.find(key(p + Eigen::Vector2d(dx, dy)));
        if (it != all_.end() && it->second.occupied) return true;
      }
    return false;
  }

 private:
  static std::pair<int, int> key(const Eigen::Vector2d& p) {
    return {static_cast<int>(std::floor(p.x() * 10)), static_cast<int>(std::floor(p.y() * 10))};
  }
  std::map<std::pair<int, int>, perception::LocalMap::ColumnSummary> all_;
};

TEST(UnseenReach, NoWalkerTheCameraMissedIsEverOutsideIt) {
  // The claim that matters: a person the camera has not seen is always in the
  // set. Walkers start anywhere the camera has not seen, walk at up to the
  // set's speed in changing directions (toward the vehicle too), turn back at
  // walls, and are caught when the camera reaches their cell; every one not
  // caught must be in the set at every frame. A camera turning round, a wall.
  UnseenReachParams p;
  p.person_speed_mps = 1.5;
  UnseenReach r(p);
  const std::vector<geometry::Aabb> walls = {box(1.0, -2.0, 1.2, 1.0), box(-3.0, 2.0, 0.0, 2.4)};
  const Eigen::Vector2d eye(0, 0);
  Seen seen;
  const double dt = 0.1;
  r.update(seen.frame(look(eye, 0.0, walls)), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Walker {
    Eigen::Vector2d at;
    double heading;
    bool caught = false;
  };
  std::vector<Walker> walkers;
  while (walkers.size() < 400) {
    const Eigen::Vector2d q(kWinMin.x() + 0.3 + u(rng) * 12.2, kWinMin.y() + 0.3 + u(rng) * 12.2);
    if (!r.possible(q)) continue;
    bool in_wall = false;
    for (const auto& w : walls) in_wall |= inBox(q, w);
    if (!in_wall) walkers.push_back({q, u(rng) * 2 * std::numbers::pi});
  }
  int checked = 0;
  for (int k = 1; k <= 60; ++k) {
    for (auto& w : walkers) {
      if (w.caught) continue;
      // Toward the vehicle half the time, else wandering.
      if (u(rng) < 0.1)
        w.heading = u(rng) < 0.5 ? std::atan2(-w.at.y(), -w.at.x()) : u(rng) * 2 * std::numbers::pi;
      const double speed = p.person_speed_mps * (0.5 + 0.5 * u(rng));
      Eigen::Vector2d next =
          w.at + speed * dt * Eigen::Vector2d(std::cos(w.heading), std::sin(w.heading));
      bool blocked = (next - kWinMin).minCoeff() < 0.05 || (kWinMax - next).minCoeff() < 0.05;
      for (const auto& b : walls) blocked |= inBox(next, b);
      if (blocked)
        w.heading += std::numbers::pi;
      else
        w.at = next;
    }
    const Columns now = look(eye, 0.25 * k, walls);
    r.update(seen.frame(now), kZ0, kSlice, kWinMin, kWinMax, dt * k, {}, eye);
    std::set<std::pair<int, int>> reached;
    for (const auto& c : now)
      reached.insert({static_cast<int>(std::floor(c.center_m.x() / p.resolution_m)),
                      static_cast<int>(std::floor(c.center_m.y() / p.resolution_m))});
    for (auto& w : walkers) {
      if (w.caught) continue;
      const std::pair<int, int> cell{static_cast<int>(std::floor(w.at.x() / p.resolution_m)),
                                     static_cast<int>(std::floor(w.at.y() / p.resolution_m))};
      // The vehicle's own cells (a person there has met it) count as caught.
      if (reached.count(cell) ||
          (w.at - eye).cwiseAbs().maxCoeff() < p.own_radius_m + p.resolution_m) {
        w.caught = true;
        continue;
      }
      ++checked;
      EXPECT_TRUE(r.possible(w.at)) << "frame " << k << " walker at " << w.at.transpose();
    }
  }
  EXPECT_GT(checked, 5000);  // many walkers stayed unseen long enough to mean something
}

TEST(UnseenReach, AroundAWallTheNearestPersonIsWhereTheyWouldComeFrom) {
  // A room behind a wall with a door: the camera has looked everywhere in
  // front of the wall, never into the room. From in front of the wall, to
  // one side of the door, the nearest possible person is through the door,
  // and the point to look at is the door.
  const std::vector<geometry::Aabb> walls = {box(-6.4, 2.0, -0.5, 2.2), box(0.5, 2.0, 6.4, 2.2)};
  UnseenReach r;
  Seen seen;
  const Eigen::Vector2d eye(2.0, 0.5);
  for (double yaw = 0.0; yaw < 6.3; yaw += 0.5)
    r.update(seen.frame(look(eye, yaw, walls)), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  Eigen::Vector2d toward;
  const double d = r.nearest(eye, &toward, 10.0);
  // Not through the wall (1.5 m up), but round by the door; into the room as
  // far as the camera saw through it.
  const double to_door = (Eigen::Vector2d(0.5, 2.2) - eye).norm();
  EXPECT_GT(d, to_door) << toward.transpose();
  EXPECT_LT(d, to_door + 1.5) << toward.transpose();
  EXPECT_LT(std::abs(toward.x()), 0.7) << toward.transpose();  // at the door
  EXPECT_GT(toward.y(), 1.7) << toward.transpose();
}

TEST(UnseenReach, TrackedPeopleAreNotUnseenOnes) {
  UnseenReach r;
  const Eigen::Vector2d eye(0, 0);
  const geometry::Aabb person = box(-3.3, -0.3, -2.7, 0.3);
  r.update(look(eye, 0.0, {}), kZ0, kSlice, kWinMin, kWinMax, 0.0, {person}, eye);
  EXPECT_FALSE(r.possible({-3.0, 0.0}));
  EXPECT_TRUE(r.possible({-3.0, 1.0}));
}

TEST(UnseenReach, KeepsWhatItKnowsWhenTheWindowMoves) {
  UnseenReach r;
  Eigen::Vector2d eye(0, 0);
  for (double yaw : {0.0, 1.2, 2.4, 3.6, 4.8})
    r.update(look(eye, yaw, {}), kZ0, kSlice, kWinMin, kWinMax, 0.0, {}, eye);
  EXPECT_FALSE(r.possible({-2.0, 0.0}));
  // The window moves 1 m east with the vehicle; the place behind is remembered.
  const Eigen::Vector2d shift(1.0, 0.0);
  eye += shift;
  Columns none;
  r.update(none, kZ0, kSlice, kWinMin + shift, kWinMax + shift, 0.1, {}, eye);
  EXPECT_FALSE(r.possible({-2.0, 0.0}));
  EXPECT_TRUE(r.possible(kWinMax + shift - Eigen::Vector2d(0.1, 0.1)));  // new, never seen
}

}  // namespace
}  // namespace sf::planning
