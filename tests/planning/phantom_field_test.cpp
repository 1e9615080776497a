// Possible unseen people (planning/phantom_field.hpp), from what a camera at
// a known pose would have reached, checked against the geometry.

#include "planner_core/planning/phantom_field.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace sf::planning {
namespace {

using Columns = std::vector<perception::LocalMap::ColumnSummary>;
constexpr double kZ0 = 0.15, kSlice = 0.3, kHalfFov = 0.759;  // 87 degrees
const Eigen::Vector2d kWinMin(-4, -6), kWinMax(8.8, 6.8);

bool crosses(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const geometry::Aabb& box) {
  for (double s = 0; s <= 1.0; s += 0.01) {
    const Eigen::Vector2d p = a + s * (b - a);
    if (p.x() >= box.min.x() && p.x() <= box.max.x() && p.y() >= box.min.y() &&
        p.y() <= box.max.y())
      return true;
  }
  return false;
}

// What a camera at `eye` looking along +x saw lately: columns within its
// field of view and 6 m, not behind a box; boxes are sure walls where seen.
Columns look(const Eigen::Vector2d& eye, const std::vector<geometry::Aabb>& boxes) {
  Columns out;
  for (double x = kWinMin.x() + 0.05; x < kWinMax.x(); x += 0.1)
    for (double y = kWinMin.y() + 0.05; y < kWinMax.y(); y += 0.1) {
      const Eigen::Vector2d c(x, y), to = c - eye;
      if (to.norm() > 6.0 || std::abs(std::atan2(to.y(), to.x())) > kHalfFov) continue;
      bool inside = false, hidden = false;
      for (const auto& b : boxes) {
        const bool in = x >= b.min.x() && x <= b.max.x() && y >= b.min.y() && y <= b.max.y();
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

PhantomField field(const Columns& cols, const Eigen::Vector2d& eye, const Eigen::Vector2d& dir,
                   const std::vector<geometry::Aabb>& tracked = {}) {
  PhantomParams on;
  on.enabled = true;  // off in the autopilot by default; the field itself is what is tested
  PhantomField f(on);
  f.update(cols, kZ0, kSlice, kWinMin, kWinMax, tracked, eye, dir);
  return f;
}

const Eigen::Vector2d kEye(0, 0), kAhead(1, 0);

TEST(PhantomField, InTheOpenTheNearestPossiblePersonIsAtTheEdgeOfWhatWasSeen) {
  const PhantomField f = field(look(kEye, {}), kEye, kAhead);
  // On the axis, 2 m ahead: the nearest unseen place in the cone is the
  // camera's range (4 m on) or its edge; far from both.
  EXPECT_GT(f.distance({2, 0}), 1.3);
  // Beyond the range: a possible person.
  EXPECT_EQ(f.distance({6.5, 0}), 0.0);
  // Never more than the straight line to the nearest point of a source cell
  // (that would be unsafe), and not much less (that would be slow).
  const auto src = f.sources();
  ASSERT_FALSE(src.empty());
  int checked = 0;
  for (double x = 0.5; x < 6.0; x += 0.37)
    for (double y = -3.0; y < 3.0; y += 0.41) {
      const Eigen::Vector2d p(x, y);
      double nearest = 1e9;
      for (const auto& s : src) {
        const Eigen::Vector2d d = ((s - p).cwiseAbs().array() - 0.1).max(0.0).matrix();
        nearest = std::min(nearest, d.norm());
      }
      EXPECT_LE(f.distance(p), nearest + 1e-9) << p.transpose();
      EXPECT_GE(f.distance(p), 0.85 * nearest - 0.35) << p.transpose();
      ++checked;
    }
  EXPECT_GT(checked, 200);
}

TEST(PhantomField, TheShadowOfAPillarIsWhereSomeoneCouldBe) {
  const geometry::Aabb pillar{Eigen::Vector3d(3, -0.3, 0), Eigen::Vector3d(3.6, 0.3, 3)};
  const PhantomField with = field(look(kEye, {pillar}), kEye, kAhead);
  const PhantomField without = field(look(kEye, {}), kEye, kAhead);
  // Just behind the pillar: unseen, a source.
  EXPECT_EQ(with.distance({4.0, 0}), 0.0);
  // Beside the pillar's front, a person from its shadow is a metre away.
  EXPECT_LT(with.distance({3.3, 0.9}), 1.0);
  EXPECT_GT(without.distance({3.3, 0.9}), 2.0);
}

TEST(PhantomField, APossiblePersonWalksAroundAWallNotThroughIt) {
  // A wall across the view: behind it unseen. In front of its middle the way
  // around its end is what counts.
  const geometry::Aabb wall{Eigen::Vector3d(3, -2, 0), Eigen::Vector3d(3.2, 2, 3)};
  const PhantomField f = field(look(kEye, {wall}), kEye, kAhead);
  const Eigen::Vector2d p(2.6, 0);
  EXPECT_GT(f.distance(p), 1.9) << "through the wall it would be 0.6 m";
}

TEST(PhantomField, OnlyTheConeAheadCounts) {
  // Never-seen space behind the camera: not a source when flying ahead, one
  // when the direction of travel is unknown.
  const Columns cols = look(kEye, {});
  EXPECT_GT(field(cols, kEye, kAhead).distance({-0.5, 0}), 1.0);
  EXPECT_EQ(field(cols, kEye, Eigen::Vector2d::Zero()).distance({-0.5, 0}), 0.0);
}

TEST(PhantomField, ATrackedPersonIsNotAPossibleUnseenOne) {
  // A person 2 m ahead hides what is behind them; their own cells are clear
  // (their prediction covers them), the shadow behind is not.
  const geometry::Aabb body{Eigen::Vector3d(2, -0.3, 0), Eigen::Vector3d(2.4, 0.3, 1.8)};
  const Columns cols = look(kEye, {body});
  Columns without_body;
  for (auto c : cols) {
    c.occupied = 0;  // people are not in the map
    without_body.push_back(c);
  }
  const geometry::Aabb footprint{Eigen::Vector3d(1.9, -0.5, 0), Eigen::Vector3d(2.5, 0.5, 1.8)};
  const PhantomField f = field(without_body, kEye, kAhead, {footprint});
  EXPECT_GT(f.distance({2.2, 0}), 0.0);
  EXPECT_EQ(f.distance({3.0, 0}), 0.0) << "behind them";
}

TEST(PhantomField, TheSafeSpeedStopsJustBeforeAPersonCouldArrive) {
  const PhantomField f = field(look(kEye, {}), kEye, kAhead);
  const Eigen::Vector2d p(2, 0);
  const double a = 3.0, commit = 0.2, r = 0.2;
  const double v = f.safeSpeed(p, r, a, commit);
  ASSERT_GT(v, 0.0);
  // Brute force: fly straight at the nearest source at v for commit, brake;
  // the person closes at v_p from (distance - radii) after the latency.
  const auto& P = f.params();
  auto contact = [&](double speed) {
    const double gap0 = f.distance(p) - r - P.person_radius_m;
    for (double t = 0; t <= commit + speed / a + 1e-9; t += 1e-3) {
      const double s = t < commit ? speed * t
                                  : speed * commit + speed * (t - commit) -
                                        0.5 * a * (t - commit) * (t - commit);
      if (s + P.person_speed_mps * (t + P.latency_s) >= gap0) return true;
    }
    return false;
  };
  EXPECT_FALSE(contact(v - 0.01));
  EXPECT_TRUE(contact(v + 0.05));
  EXPECT_TRUE(f.outOfReach(p, 0.0, r));
  EXPECT_EQ(f.safeSpeed({6.5, 0}, r, a, commit), 0.0) << "at a possible person";
}

}  // namespace
}  // namespace sf::planning
