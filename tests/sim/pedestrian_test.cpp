#include "sim/pedestrian.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace sf::sim {
namespace {

PersonSpec corridorWalker() {
  PersonSpec p;
  p.name = "walker";
  p.waypoints_m = {{12, 0}, {3, 0}};
  p.speed_mps = 1.0;
  return p;
}

TEST(Pedestrian, BackAndForthAlongTheCorridor) {
  const PedestrianPath path(corridorWalker(), BodyParams{});
  EXPECT_DOUBLE_EQ(path.cycleLength(), 18.0);
  struct Expect {
    double t, x, vx;
  };
  // Starts at x = 12 walking toward -x, turns at x = 3 at t = 9, back at 12 at t = 18.
  for (const auto& e :
       {Expect{0, 12, -1}, Expect{4.5, 7.5, -1}, Expect{8.999, 3.001, -1}, Expect{9.5, 3.5, 1},
        Expect{13.5, 7.5, 1}, Expect{18.0, 12, -1}, Expect{22.5, 7.5, -1}}) {
    const PersonState s = path.at(e.t);
    EXPECT_NEAR(s.position_m.x(), e.x, 1e-9) << "t=" << e.t;
    EXPECT_NEAR(s.position_m.y(), 0.0, 1e-12);
    EXPECT_NEAR(s.velocity_mps.x(), e.vx, 1e-12) << "t=" << e.t;
  }
}

TEST(Pedestrian, VelocityIsTheDerivativeOfPosition) {
  PersonSpec p;
  p.waypoints_m = {{0, 0}, {3, 4}, {3, -2}};
  p.mode = PathMode::kLoop;
  p.speed_mps = 1.3;
  p.phase = 0.37;
  const PedestrianPath path(p, BodyParams{});
  EXPECT_NEAR(path.cycleLength(), 5 + 6 + std::sqrt(9 + 4), 1e-12);
  const double h = 1e-6;
  // The corners' times, from the arc lengths of the waypoints (0, 5, 11 m of 11 + sqrt(13)).
  const double cycle = path.cycleLength();
  auto nearCorner = [&](double t) {
    for (double corner_s : {0.0, 5.0, 11.0}) {
      const double s = std::fmod(p.phase * cycle + p.speed_mps * t - corner_s, cycle);
      const double off = std::min(std::abs(s), cycle - std::abs(s)) / p.speed_mps;
      if (off < 2 * h) return true;
    }
    return false;
  };
  int checked = 0, samples = 0;
  for (double t = 0.05; t < 30; t += 0.71) {
    ++samples;
    if (nearCorner(t)) continue;  // the difference straddles a corner (none does on this grid)
    const Eigen::Vector2d fd = (path.at(t + h).position_m - path.at(t - h).position_m) / (2 * h);
    const PersonState s = path.at(t);
    EXPECT_LT((fd - s.velocity_mps).norm(), 1e-6) << "t = " << t;
    EXPECT_NEAR(s.velocity_mps.norm(), 1.3, 1e-12);
    EXPECT_NEAR(s.heading_rad, std::atan2(s.velocity_mps.y(), s.velocity_mps.x()), 1e-12);
    ++checked;
  }
  EXPECT_EQ(checked, samples);
  // Periodic with the cycle.
  const double period = path.cycleLength() / p.speed_mps;
  EXPECT_NEAR((path.at(3.0).position_m - path.at(3.0 + period).position_m).norm(), 0.0, 1e-9);
}

TEST(Pedestrian, PhaseShiftsTheStart) {
  PersonSpec p = corridorWalker();
  p.phase = 0.5;  // half a cycle: at x = 3, about to walk back toward x = 12
  const PersonState s = PedestrianPath(p, BodyParams{}).at(0.0);
  EXPECT_NEAR(s.position_m.x(), 3.0, 1e-9);
  EXPECT_NEAR(s.velocity_mps.x(), 1.0, 1e-12);
}

TEST(Pedestrian, StandingPersonStaysPut) {
  PersonSpec p = corridorWalker();
  p.speed_mps = 0.0;
  const PedestrianPath path(p, BodyParams{});
  EXPECT_EQ(path.at(0).position_m, path.at(100).position_m);
  EXPECT_EQ(path.at(100).velocity_mps.norm(), 0.0);
}

TEST(Pedestrian, StopsAtEachTurnForThePause) {
  PersonSpec p = corridorWalker();
  p.pause_s = 4.0;  // 9 s out, 4 s standing at x = 3, 9 s back, 4 s standing at x = 12
  const PedestrianPath path(p, BodyParams{});
  struct Expect {
    double t, x, vx;
  };
  for (const auto& e : {Expect{4.5, 7.5, -1}, Expect{9.5, 3, 0}, Expect{12.9, 3, 0},
                        Expect{13.5, 3.5, 1}, Expect{21.9, 11.9, 1}, Expect{23, 12, 0},
                        Expect{25.9, 12, 0}, Expect{26.5, 11.5, -1}, Expect{26 + 9.5, 3, 0}}) {
    const PersonState s = path.at(e.t);
    EXPECT_NEAR(s.position_m.x(), e.x, 1e-9) << "t=" << e.t;
    EXPECT_NEAR(s.velocity_mps.x(), e.vx, 1e-12) << "t=" << e.t;
  }
  // The phase is a fraction of the cycle's time (26 s): 0.5 is 13 s in.
  p.phase = 0.5;
  EXPECT_NEAR(PedestrianPath(p, BodyParams{}).at(0.5).position_m.x(), 3.5, 1e-9);
  // A loop stands once per cycle, at its first waypoint.
  PersonSpec loop;
  loop.waypoints_m = {{0, 0}, {4, 0}, {4, 3}};
  loop.mode = PathMode::kLoop;
  loop.pause_s = 2.0;  // 12 m around in 12 s, then 2 s at (0, 0)
  const PedestrianPath around(loop, BodyParams{});
  EXPECT_NEAR((around.at(12.5).position_m - Eigen::Vector2d(0, 0)).norm(), 0.0, 1e-9);
  EXPECT_EQ(around.at(12.5).velocity_mps.norm(), 0.0);
  EXPECT_NEAR((around.at(15.0).position_m - Eigen::Vector2d(1, 0)).norm(), 0.0, 1e-9);
}

TEST(Pedestrian, BodyFacesTheWalkingDirection) {
  PersonSpec p;
  p.waypoints_m = {{0, 0}, {0, 10}};  // walking along +y
  const PersonState s = PedestrianPath(p, BodyParams{}).at(2.0);
  EXPECT_NEAR(s.heading_rad, std::numbers::pi / 2, 1e-12);
  // 0.3 m deep along y, 0.5 m wide along x, 1.75 m tall, standing on the floor.
  const auto c = s.body.corners();
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& v : c) {
    min_x = std::min(min_x, v.x());
    max_x = std::max(max_x, v.x());
    min_y = std::min(min_y, v.y());
    max_y = std::max(max_y, v.y());
  }
  EXPECT_NEAR(max_x - min_x, 0.5, 1e-12);
  EXPECT_NEAR(max_y - min_y, 0.3, 1e-12);
  EXPECT_DOUBLE_EQ(c[0].z(), 0.0);
  EXPECT_DOUBLE_EQ(c[7].z(), 1.75);
}

}  // namespace
}  // namespace sf::sim
