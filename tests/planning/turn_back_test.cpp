// People lost from view who may have turned back (planning/turn_back.hpp):
// the line their hypotheses fill, the wall that turns them, what the camera
// and the vehicle rule out (for good, as the hypotheses walk on), and who
// counts as found again.

#include "planner_core/planning/turn_back.hpp"

#include "planner_core/geometry/pose.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::planning {
namespace {

const geometry::Aabb kOpenHall{Eigen::Vector3d(-50, -50, 0), Eigen::Vector3d(50, 50, 3)};
const Eigen::Vector3d kFarAway(40, 40, 1.2);  // the vehicle, out of everyone's way

TurnBackParams on() {
  TurnBackParams p;
  p.enabled = true;  // off by default in the autopilot
  return p;
}

perception::Track walker(int id, const Eigen::Vector2d& p, const Eigen::Vector2d& v, double at_s,
                         perception::TrackStatus status) {
  perception::Track t;
  t.id = id;
  t.status = status;
  t.motion = perception::MotionState::kMoving;
  t.last_update_s = at_s;
  t.created_s = at_s - 1.0;  // followed for a second
  t.hits = 30;
  t.width_m = 0.5;
  t.height_m = 1.75;
  // The covariance of a filter that has followed them for a second.
  perception::ConstantVelocityKF kf(perception::KalmanParams{}, p - v);
  for (int k = 1; k <= 30; ++k) {
    kf.predict(1.0 / 30);
    kf.update(p - v + v * (k / 30.0));
  }
  perception::ConstantVelocityKF::Vec4 x;
  x << p, v;
  t.kf = perception::ConstantVelocityKF::withState(kf, x);
  return t;
}

/// Measured walking +x at 1 m/s through (0, 0) at t = 0, then lost.
TurnBackMemory lostAtTheOrigin(const perception::LocalMap& map,
                               const geometry::Aabb& fence = kOpenHall) {
  TurnBackMemory m(on());
  const auto seen = walker(7, {0, 0}, {1, 0}, 0.0, perception::TrackStatus::kConfirmed);
  m.update(0.0, {&seen}, map, fence, kFarAway, 0.2);
  EXPECT_TRUE(m.people().empty()) << "nobody is lost yet";
  const auto lost = walker(7, {0, 0}, {1, 0}, 0.0, perception::TrackStatus::kLost);
  m.update(0.4, {&lost}, map, fence, kFarAway, 0.2);
  EXPECT_EQ(m.people().size(), 1u);
  return m;
}

bool near(const TurnBackMemory& m, double x, double y, double t, double z = 1.0) {
  return m.near(Eigen::Vector3d(x, y, z), t, 0.05);
}

// A frame from `cam` looking along `yaw` that sees nothing nearer than d.
sensor::RgbdFrame openFrame(const Eigen::Vector3d& cam, double yaw, double d) {
  sensor::RgbdFrame f;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(160, 120, geometry::deg2rad(87), geometry::deg2rad(58));
  f.depth_mm = sensor::DepthImageMm(160, 120, 1, static_cast<std::uint16_t>(std::lround(d * 1000)));
  f.T_world_camera = geometry::forwardCameraPose(cam, yaw);
  return f;
}

perception::LocalMap mapAround(const Eigen::Vector3d& at) {
  perception::LocalMapParams p;
  p.pixel_stride = 1;
  perception::LocalMap map(p);
  map.recenter(at);
  return map;
}

TEST(TurnBack, TheHypothesesFillTheirLineEitherSideOfWhereTheyWereLost) {
  const auto map = mapAround({0, 0, 1});
  const TurnBackMemory m = lostAtTheOrigin(map);
  // Two seconds on: turned at once (2 m back), never (2 m on), or in between.
  for (const double x : {-1.9, -1.0, 0.0, 1.0, 1.9}) EXPECT_TRUE(near(m, x, 0.0, 2.0)) << x;
  // Not past either end (their body, 0.15 m a metre walked for their speed).
  EXPECT_FALSE(near(m, 2.8, 0.0, 2.0));
  EXPECT_FALSE(near(m, -2.8, 0.0, 2.0));
  // Not far off their line (their body, and twice the filter's doubt about
  // their way: 9 cm a metre walked).
  EXPECT_TRUE(near(m, 0.0, 0.35, 2.0));
  EXPECT_FALSE(near(m, 0.0, 0.6, 2.0));
  EXPECT_FALSE(near(m, 0.0, 0.0, 2.0, /*z=*/2.2)) << "above their heads";
  // Planned around as prisms covering the same.
  const auto obstacles = m.obstacles(2.0, 5, 0.1, 0.0);
  ASSERT_EQ(obstacles.size(), 1u);
  const auto& hull = obstacles[0].segment_hulls[0];
  EXPECT_TRUE(geometry::contains(hull.footprint, {1.9, 0.0}));
  EXPECT_TRUE(geometry::contains(hull.footprint, {-1.9, 0.0}));
  EXPECT_FALSE(geometry::contains(hull.footprint, {0.0, 0.6}));
  EXPECT_NEAR(hull.z_max_m, 1.75, 1e-9);
}

TEST(TurnBack, AWallAheadTurnsThemAll) {
  // The geofence's edge 1.25 m ahead: their body (0.25 m) meets it after 1 m.
  const geometry::Aabb fence{Eigen::Vector3d(-50, -50, 0), Eigen::Vector3d(1.25, 50, 3)};
  const auto map = mapAround({0, 0, 1});
  const TurnBackMemory m = lostAtTheOrigin(map, fence);
  ASSERT_NEAR(m.people()[0].wall_ahead_m, 1.0, 0.1);
  // Three seconds on, everyone has turned by the wall: they are 1 to 3 m back.
  EXPECT_TRUE(near(m, -2.0, 0.0, 3.0));
  EXPECT_TRUE(near(m, -1.2, 0.0, 3.0));
  EXPECT_FALSE(near(m, 0.5, 0.0, 3.0)) << "nobody can still be ahead";
  EXPECT_FALSE(near(m, 1.0, 0.0, 3.0));
}

TEST(TurnBack, AWallSeenAheadTurnsThemButAPillarIsWalkedRound) {
  // A camera behind them looks along their line for a second: at 2 m (x =
  // 1.5) it sees a wall across the whole view, or only a pillar 0.5 m wide
  // on their line with the hall's far wall 3 m behind it.
  const Eigen::Vector3d cam(-0.5, 0.0, 1.2);
  for (const bool pillar : {false, true}) {
    auto map = mapAround(cam);
    sensor::RgbdFrame f = openFrame(cam, 0.0, pillar ? 5.0 : 2.0);
    if (pillar) {
      const double half = 0.25 / 2.0 * f.intrinsics.fx;  // 0.25 m at 2 m, in pixels
      for (int v = 0; v < f.depth_mm.height; ++v)
        for (int u = 0; u < f.depth_mm.width; ++u)
          if (std::abs(u + 0.5 - f.intrinsics.cx) < half) f.depth_mm.at(u, v) = 2000;
    }
    for (int k = 0; k < 30; ++k) map.integrate(f, {});
    // Then it looks away (the line not seen now rules nobody out).
    map.integrate(openFrame(cam, M_PI, 5.0), {});
    const TurnBackMemory m = lostAtTheOrigin(map);
    ASSERT_EQ(m.people().size(), 1u);
    if (pillar) {
      // (The far wall behind the pillar is in its shadow: not seen there.)
      EXPECT_GT(m.people()[0].wall_ahead_m, 3.0) << "the pillar does not turn them";
      EXPECT_TRUE(near(m, 2.5, 0.0, 2.5)) << "walked round it, still on";
    } else {
      EXPECT_NEAR(m.people()[0].wall_ahead_m, 1.25, 0.15);
      EXPECT_FALSE(near(m, 2.5, 0.0, 2.5)) << "nobody walks through a wall";
    }
  }
}

TEST(TurnBack, WhatTheCameraSeesFreeIsRuledOutForGood) {
  // At t = 2 a camera 3 m to the side of their line looks across it: its
  // rays reach the line from x = -3 to about 1.4 (the frame's rays leave
  // gaps toward the edge of the view). Everyone who turned back, and is on
  // that stretch, was not there. Those who turned in the last 0.5 s, and
  // those walking on, were beyond it.
  const Eigen::Vector3d cam(-1.0, -3.0, 1.2);
  auto map = mapAround(cam);
  TurnBackMemory m = lostAtTheOrigin(map);
  ASSERT_TRUE(near(m, -1.0, 0.0, 2.0));
  map.integrate(openFrame(cam, M_PI / 2, 6.0), {});
  m.update(2.0, {}, map, kOpenHall, kFarAway, 0.2);
  EXPECT_FALSE(near(m, -1.5, 0.0, 2.0));
  EXPECT_FALSE(near(m, 0.0, 0.0, 2.0));
  EXPECT_TRUE(near(m, 1.9, 0.0, 2.0)) << "beyond the rays: still possible";
  // A second on, unseen: who was not on the line then is not on it now
  // where they would have walked (1 m further back, give or take their
  // speed's 0.45 m and their body); those beyond are.
  EXPECT_FALSE(near(m, -1.5, 0.0, 3.0));
  EXPECT_FALSE(near(m, -1.3, 0.0, 3.0));
  EXPECT_TRUE(near(m, 1.0, 0.0, 3.0));
  EXPECT_TRUE(near(m, 3.0, 0.0, 3.0)) << "the front walks on";
}

TEST(TurnBack, NobodyOnTheLineWalkedIntoTheVehicle) {
  const auto map = mapAround({0, 0, 1});
  TurnBackMemory m = lostAtTheOrigin(map);
  // The vehicle hovers on their line 1 m behind where they were lost, from
  // t = 0.4 to 2: everyone who would have walked back through it by then is gone.
  for (double t = 0.5; t <= 2.0 + 1e-9; t += 1.0 / 30)
    m.update(t, {}, map, kOpenHall, Eigen::Vector3d(-1.0, 0.0, 1.2), 0.2);
  EXPECT_FALSE(near(m, -1.9, 0.0, 2.0));
  EXPECT_TRUE(near(m, -0.3, 0.0, 2.0)) << "turned later: still coming";
  EXPECT_TRUE(near(m, 1.9, 0.0, 2.0));
  // Above their heads it rules nothing out.
  TurnBackMemory high = lostAtTheOrigin(map);
  for (double t = 0.5; t <= 2.0 + 1e-9; t += 1.0 / 30)
    high.update(t, {}, map, kOpenHall, Eigen::Vector3d(-1.0, 0.0, 2.4), 0.2);
  EXPECT_TRUE(near(high, -1.9, 0.0, 2.0));
}

TEST(TurnBack, FoundAgainOnlyBySomeoneWalkingAsTheyWould) {
  const auto map = mapAround({0, 0, 1});
  {  // their own track measured again
    TurnBackMemory m = lostAtTheOrigin(map);
    const auto back = walker(7, {1.0, 0}, {1, 0}, 1.5, perception::TrackStatus::kConfirmed);
    m.update(1.5, {&back}, map, kOpenHall, kFarAway, 0.2);
    EXPECT_TRUE(m.people().empty());
  }
  {  // a new track on their line, walking back the way they came
    TurnBackMemory m = lostAtTheOrigin(map);
    const auto back = walker(9, {-1.0, 0.1}, {-1, 0}, 2.0, perception::TrackStatus::kConfirmed);
    m.update(2.0, {&back}, map, kOpenHall, kFarAway, 0.2);
    EXPECT_TRUE(m.people().empty());
  }
  {  // someone tracked while they still were is someone else, walking back or not
    TurnBackMemory m = lostAtTheOrigin(map);
    auto other = walker(8, {-1.0, 0.1}, {-1, 0}, 2.0, perception::TrackStatus::kConfirmed);
    other.created_s = -0.5;
    m.update(2.0, {&other}, map, kOpenHall, kFarAway, 0.2);
    EXPECT_EQ(m.people().size(), 1u);
  }
  {  // someone else walking their way behind them is not them coming back
    TurnBackMemory m = lostAtTheOrigin(map);
    const auto other = walker(9, {-1.0, 0.1}, {1, 0}, 2.0, perception::TrackStatus::kConfirmed);
    m.update(2.0, {&other}, map, kOpenHall, kFarAway, 0.2);
    EXPECT_EQ(m.people().size(), 1u);
  }
  {  // forgotten after forget_after_s
    TurnBackMemory m = lostAtTheOrigin(map);
    m.update(m.params().forget_after_s + 0.1, {}, map, kOpenHall, kFarAway, 0.2);
    EXPECT_TRUE(m.people().empty());
  }
}

TEST(TurnBack, ATrackResetJustBeforeItWasLostKeepsTheWayItWalked) {
  // At the edge of the view a jump of the measurement restarts the filter at
  // rest; lost then, they are taken as last seen walking.
  const auto map = mapAround({0, 0, 1});
  TurnBackMemory m(on());
  const auto walking = walker(7, {0, 0}, {1, 0}, 0.0, perception::TrackStatus::kConfirmed);
  m.update(0.0, {&walking}, map, kOpenHall, kFarAway, 0.2);
  auto reset = walker(7, {0.4, 0.1}, {0, 0}, 0.2, perception::TrackStatus::kConfirmed);
  m.update(0.2, {&reset}, map, kOpenHall, kFarAway, 0.2);
  reset.status = perception::TrackStatus::kLost;
  m.update(0.6, {&reset}, map, kOpenHall, kFarAway, 0.2);
  ASSERT_EQ(m.people().size(), 1u);
  EXPECT_NEAR(m.people()[0].u.x(), 1.0, 1e-9);
  EXPECT_TRUE(near(m, -1.5, 0.0, 2.0));
}

}  // namespace
}  // namespace sf::planning
