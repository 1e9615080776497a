// Take-off and landing among people, with no simulator: the column check
// against a walk worked out by hand, the touchdown choice against brute force
// over the same candidates, and the executor over FakeVehicle with people put
// where a test wants them: a take-off waits, a climb stops and goes on, a
// landing moves off a person's way, a descent is aborted and tried again.

#include "skills/ground_guard.hpp"
#include "../vehicle/fake_vehicle.hpp"
#include "planner_core/geometry/pose.hpp"
#include "skills/executor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace sf::skills {
namespace {

using nlohmann::json;
using vehicle::FakeVehicle;

perception::Track person(int id, Eigen::Vector2d p, Eigen::Vector2d v, double t,
                         perception::TrackStatus status = perception::TrackStatus::kConfirmed) {
  perception::Track tr;
  tr.id = id;
  tr.status = status;
  tr.class_id = perception::kClassPerson;
  tr.kf = perception::ConstantVelocityKF::withState(
      perception::ConstantVelocityKF(perception::KalmanParams{}, p),
      (Eigen::Vector4d() << p, v).finished());
  tr.last_update_s = t;
  tr.width_m = 0.5;
  return tr;
}

TEST(GroundGuard, AWalkerHeadingForTheColumnEntersItWhenWorkedOutByHand) {
  const GroundParams p;
  // 4 m away walking straight at it at 1 m/s: the distance 4 - tau meets the
  // kept radius 0.9 + 0.25 + 0.15 tau at tau = 2.85 / 1.15 = 2.478 s; sampled
  // every 0.1 s, the first sample inside is 2.5 s.
  const auto in = columnThreat({0, 0}, {person(7, {4, 0}, {-1, 0}, 10.0)}, 10.0, 4.0, p);
  ASSERT_TRUE(in.has_value());
  EXPECT_EQ(in->track_id, 7);
  EXPECT_NEAR(in->in_s, 2.5, 1e-9);
  EXPECT_NEAR(in->distance_m, 4.0, 1e-9);
  // Within a horizon shorter than that, no threat; walking away, none.
  EXPECT_FALSE(columnThreat({0, 0}, {person(7, {4, 0}, {-1, 0}, 10.0)}, 10.0, 2.4, p));
  EXPECT_FALSE(columnThreat({0, 0}, {person(7, {4, 0}, {1, 0}, 10.0)}, 10.0, 10.0, p));
  // Standing beside it: a threat now.
  const auto beside = columnThreat({0, 0}, {person(3, {0.8, 0.3}, {0, 0}, 10.0)}, 10.0, 1.0, p);
  ASSERT_TRUE(beside.has_value());
  EXPECT_DOUBLE_EQ(beside->in_s, 0.0);
  // A tentative track is not a person yet; a lost one counts for lost_track_s.
  EXPECT_FALSE(
      columnThreat({0, 0}, {person(3, {0.8, 0}, {0, 0}, 10.0, perception::TrackStatus::kTentative)},
                   10.0, 1.0, p));
  const auto lost = person(3, {0.8, 0}, {0, 0}, 10.0, perception::TrackStatus::kLost);
  EXPECT_TRUE(columnThreat({0, 0}, {lost}, 10.0 + p.lost_track_s - 0.1, 1.0, p));
  EXPECT_FALSE(columnThreat({0, 0}, {lost}, 10.0 + p.lost_track_s + 0.1, 1.0, p));
}

TEST(GroundGuard, AWalkwayGoesOnPastWhereItWasSeen) {
  const std::vector<Walkway> ways = {{{{0, 0}, {1, 0}, {2, 0}, {4, 0}}, 0.0}};
  EXPECT_NEAR(walkwayDistance({3, 0.5}, ways), 0.5, 1e-12);
  EXPECT_NEAR(walkwayDistance({5, 0}, ways), 1.0, 1e-12);          // past the end, not extended
  EXPECT_NEAR(walkwayDistance({5, 0}, ways, 1.5), 0.0, 1e-12);     // on its way on
  EXPECT_NEAR(walkwayDistance({7, 0}, ways, 1.5), 1.5, 1e-12);     // beyond the extension
  EXPECT_NEAR(walkwayDistance({-1, 0.3}, ways, 1.5), 0.3, 1e-12);  // and before its start
  EXPECT_GT(walkwayDistance({0, 0}, {}), 1e8);
}

// The map seeing a wall 2 m ahead (+x) of a camera at the origin.
perception::LocalMap mapWithAWallAt2m() {
  perception::LocalMap map{perception::LocalMapParams{}};
  sensor::RgbdFrame f;
  f.intrinsics =
      sensor::PinholeIntrinsics::fromFov(160, 120, geometry::deg2rad(87), geometry::deg2rad(58));
  f.depth_mm = sensor::DepthImageMm(160, 120, 1, 2000);
  f.T_world_camera = geometry::forwardCameraPose(Eigen::Vector3d(0, 0, 1.2), 0.0);
  for (int k = 0; k < 3; ++k) map.integrate(f, {});
  return map;
}

TEST(GroundGuard, AWalkwayIsDrawnOnToTheWallItLeadsTo) {
  const perception::LocalMap map = mapWithAWallAt2m();
  ASSERT_TRUE(map.isOccupied({2.05, 0, 1.2}));
  const geometry::Aabb fence{Eigen::Vector3d(-6, -10, 0), Eigen::Vector3d(10, 10, 3)};
  const std::vector<Walkway> seen = {{{{-3, 0}, {-2, 0}, {-1, 0}}, 0.0},
                                     {{{0, 5}}, 0.0}};  // one point: no direction
  const auto ways = extendToWalls(seen, map, fence, 8.0);
  ASSERT_EQ(ways.size(), 2u);
  const auto& w = ways[0].points;
  // On toward +x until just before the wall, not through it ...
  EXPECT_GT(w.back().x(), 1.7);
  EXPECT_LT(w.back().x(), 2.0);
  EXPECT_NEAR(w.back().y(), 0.0, 1e-9);
  // ... and back toward -x to the geofence (nothing seen there), not beyond.
  EXPECT_NEAR(w.front().x(), -6.0, 0.11);
  EXPECT_GE(w.front().x(), -6.0);
  EXPECT_LT(walkwayDistance({1.5, 0.2}, ways), 0.21);
  EXPECT_GT(walkwayDistance({1.5, 0.2}, seen, 1.5), 1.0);  // past the 1.5 m a walkway always goes
  EXPECT_EQ(ways[1].points.size(), 1u);
  // At most max_m.
  const auto short_ways = extendToWalls(seen, map, fence, 2.0);
  EXPECT_NEAR(short_ways[0].points.back().x(), 1.0, 0.11);
  EXPECT_NEAR(short_ways[0].points.front().x(), -5.0, 0.11);
}

TouchdownQuery queryAt(const Eigen::Vector2d& at, double t) {
  TouchdownQuery q;
  q.asked = q.wanted = at;
  q.here = Eigen::Vector3d(at.x(), at.y(), 1.2);
  q.t_s = t;
  q.descent_s = 2.4;
  q.geofence = {Eigen::Vector3d(-10, -10, 0), Eigen::Vector3d(10, 10, 3)};
  q.fence_margin_m = 0.3;
  return q;
}

TEST(GroundGuard, TheTouchdownIsTheNearestPointOffEveryonesWayAndAgreesWithBruteForce) {
  const GroundParams p;
  const perception::LocalMap map{perception::LocalMapParams{}};
  // Someone walked along y = 0 and a person stands at (2, 1.5).
  const std::vector<Walkway> ways = {{{{-6, 0}, {6, 0}}, 0.0}};
  const std::vector<perception::Track> people = {person(1, {2, 1.5}, {0, 0}, 0.0)};
  const TouchdownChoice c = chooseTouchdown(queryAt({0, 0}, 0.0), people, ways, map, p);
  ASSERT_TRUE(c.point.has_value());
  EXPECT_EQ(c.why_not_wanted, "people were seen walking across it");
  EXPECT_GE(std::abs(c.point->y()), p.walkway_clear_m);
  EXPECT_GE((*c.point - Eigen::Vector2d(2, 1.5)).norm(), p.clear_radius_m + 0.25);
  // Brute force over the same rings: no clear candidate is nearer by a quarter
  // metre (clear: off the walkway, out of the person's column).
  const double chosen = c.point->norm();
  for (double r = 0.5; r <= 3.0 + 1e-9; r += 0.5)
    for (int k = 0; k < 64; ++k) {
      const Eigen::Vector2d q =
          r * Eigen::Vector2d(std::cos(k * M_PI / 32), std::sin(k * M_PI / 32));
      const bool clear =
          walkwayDistance(q, ways, p.walkway_extend_m) >= p.walkway_clear_m &&
          !columnThreat(q, people, 0.0, q.norm() / p.approach_speed_mps + 2.4 + p.land_watch_s, p);
      if (clear) {
        EXPECT_GT(q.norm(), chosen - 0.25 - 1e-9) << q.transpose();
      }
    }
  // Moved off to the side away from the person: below the walkway.
  EXPECT_LT(c.point->y(), 0.0);
  // Nothing in the way: the wanted point itself.
  const TouchdownChoice here = chooseTouchdown(queryAt({0, 5}, 0.0), people, ways, map, p);
  ASSERT_TRUE(here.point.has_value());
  EXPECT_TRUE(here.why_not_wanted.empty());
  EXPECT_EQ(*here.point, Eigen::Vector2d(0, 5));
}

TEST(GroundGuard, AHomeBesideTheGeofencesEdgeIsMovedInward) {
  // The geofence's edge is often a wall the camera never saw (behind a vehicle
  // that took off facing away from it): a home 0.11 m from one, as a varied
  // start put it in the doorway, was touched on the way down after the
  // estimate drifted 0.09 m in the climb. Nobody about, nothing mapped.
  const GroundParams p;
  const perception::LocalMap map{perception::LocalMapParams{}};
  const double edge = -10.0;  // queryAt's fence: x from -10
  const TouchdownChoice near_edge = chooseTouchdown(queryAt({edge + 0.31, 0}, 0.0), {}, {}, map, p);
  ASSERT_TRUE(near_edge.point.has_value());
  EXPECT_EQ(near_edge.why_not_wanted, "it is too close to the edge of the geofence");
  EXPECT_GE(near_edge.point->x(), edge + p.static_clear_m - 1e-9);
  EXPECT_LT((*near_edge.point - Eigen::Vector2d(edge + 0.31, 0)).norm(), 0.75);
  // Past the fence's clearance it is taken as asked ...
  const TouchdownChoice clear = chooseTouchdown(queryAt({edge + 0.5, 0}, 0.0), {}, {}, map, p);
  ASSERT_TRUE(clear.point.has_value());
  EXPECT_TRUE(clear.why_not_wanted.empty()) << clear.why_not_wanted;
  // ... and outside it is named for what it is.
  EXPECT_EQ(chooseTouchdown(queryAt({edge - 0.5, 0}, 0.0), {}, {}, map, p).why_not_wanted,
            "it is outside the geofence");
}

TEST(GroundGuard, NoTouchdownWhenEveryPointWithinTheRadiusIsSomeonesWay) {
  GroundParams p;
  const perception::LocalMap map{perception::LocalMapParams{}};
  // Ways every metre across the whole search area.
  std::vector<Walkway> ways;
  for (int y = -4; y <= 4; ++y) ways.push_back({{{-6.0, double(y)}, {6.0, double(y)}}, 0.0});
  p.walkway_clear_m = 0.6;
  const TouchdownChoice c = chooseTouchdown(queryAt({0, 0}, 0.0), {}, ways, map, p);
  EXPECT_FALSE(c.point.has_value());
  EXPECT_FALSE(c.why_not_wanted.empty());
}

TEST(GroundGuard, AWayToAPointThatCrossesAWalkerIsRefused) {
  const GroundParams p;
  const perception::LocalMap map{perception::LocalMapParams{}};
  // The vehicle at (0, 0) asked to land at (0, 3); a walker crosses the
  // way at y = 1.5 at 1 m/s, arriving as the vehicle would.
  TouchdownQuery q = queryAt({0, 3}, 0.0);
  q.here = Eigen::Vector3d(0, 0, 1.2);
  const std::vector<perception::Track> walker = {person(1, {-2, 1.5}, {1, 0}, 0.0)};
  const TouchdownChoice c = chooseTouchdown(q, walker, {}, map, p);
  EXPECT_NE(c.why_not_wanted, "");  // the point is clear, the way there is not
}

// --- the executor over FakeVehicle ---

vehicle::Site site() {
  vehicle::Site s;
  s.geofence = {Eigen::Vector3d(-10, -10, 0), Eigen::Vector3d(10, 10, 3)};
  s.max_speed_mps = 1.5;
  return s;
}

std::vector<Step> stepsOf(const char* script, const MissionExecutor& e) {
  const auto r = validateScript(json::parse(script), e.world(), e.snapshot());
  EXPECT_TRUE(r.ok()) << toString(r.problems);
  return r.steps;
}

struct Flown {
  std::vector<MissionEvent> events;
  const MissionEvent* find(const std::string& type) const {
    for (const auto& e : events)
      if (e.type == type) return &e;
    return nullptr;
  }
  int count(const std::string& type) const {
    return static_cast<int>(std::count_if(events.begin(), events.end(),
                                          [&](const MissionEvent& e) { return e.type == type; }));
  }
};

/// Ticks until the mission ends or `seconds` pass; `at(t)` runs before every
/// tick with the time since the start.
Flown fly(MissionExecutor& exec, FakeVehicle& v, double seconds,
          const std::function<void(double)>& at = {}) {
  Flown r;
  auto taken = exec.takeEvents();
  r.events.insert(r.events.end(), taken.begin(), taken.end());
  const double t0 = v.time();
  while (v.time() - t0 < seconds && (exec.running() || !exec.maneuver().empty())) {
    if (at) at(v.time() - t0);
    auto ev = exec.tick();
    r.events.insert(r.events.end(), ev.begin(), ev.end());
  }
  return r;
}

TEST(GroundPhases, ATakeOffWaitsForAPersonBesideTheVehicleAndGoesWhenTheyLeave) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"}]})", exec)));
  double armed_at = -1.0;
  const Flown r = fly(exec, v, 60.0, [&](double t) {
    // Standing 0.8 m away until t = 6 s, then gone.
    v.setTracks(t < 6.0 ? std::vector<perception::Track>{person(1, {0.8, 0}, {0, 0}, v.time())}
                        : std::vector<perception::Track>{});
    if (v.armed() && armed_at < 0) armed_at = t;
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const MissionEvent* wait = r.find("takeoff_waiting");
  ASSERT_NE(wait, nullptr);
  EXPECT_NE(wait->message.find("0.8 m away"), std::string::npos) << wait->message;
  ASSERT_NE(r.find("takeoff_clear"), nullptr);
  EXPECT_GE(armed_at, 6.0);  // not armed while they stood there
  EXPECT_LT(armed_at, 6.5);
  EXPECT_NEAR(v.state().position_m.z(), 1.2, 1e-6);
}

TEST(GroundPhases, ATakeOffFailsWhenAPersonStaysAndNothingMoved) {
  FakeVehicle v(site(), {0, 0, 0});
  ExecutorParams params;
  params.ground.takeoff_wait_s = 5.0;
  MissionExecutor exec(v, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"}]})", exec)));
  fly(exec, v, 30.0, [&](double) { v.setTracks({person(1, {0.5, 0.5}, {0, 0}, v.time())}); });
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("after waiting 5.0 s to take off"), std::string::npos)
      << exec.report().reason;
  EXPECT_FALSE(v.armed());
  EXPECT_TRUE(exec.landed());
  EXPECT_DOUBLE_EQ(v.state().position_m.z(), 0.0);
}

TEST(GroundPhases, AClimbStopsForAPersonComingAndGoesOnWhenTheyHavePassed) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff",
      "altitude_m": 2.0}]})",
                                      exec)));
  double stopped_z = -1.0, highest_while_near = 0.0;
  const Flown r = fly(exec, v, 60.0, [&](double t) {
    // From t = 1 s a walker comes from 3 m at 1 m/s, passes 0.5 m beside the
    // column and walks on: in view from t = 1 s to t = 8 s.
    if (t >= 1.0 && t < 8.0) {
      const double x = 3.0 - (t - 1.0);
      v.setTracks({person(1, {x, 0.5}, {-1, 0}, v.time())});
      if (std::abs(x) < 1.5)
        highest_while_near = std::max(highest_while_near, v.state().position_m.z());
    } else {
      v.setTracks({});
    }
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const MissionEvent* stop = r.find("climb_stopped");
  ASSERT_NE(stop, nullptr);
  stopped_z = stop->data.value("z_m", -1.0);
  EXPECT_GT(stopped_z, 0.0);
  EXPECT_LT(stopped_z, 1.5);
  EXPECT_NE(r.find("climb_resumed"), nullptr);
  // It did not climb on while they were near (FakeVehicle holds exactly).
  EXPECT_NEAR(highest_while_near, stopped_z, 0.05);
  EXPECT_NEAR(v.state().position_m.z(), 2.0, 1e-6);
}

TEST(GroundPhases, ALandingMovesOffAPersonsWayAndSaysSo) {
  FakeVehicle v(site(), {0, 0, 1.2});
  MissionExecutor exec(v);
  ASSERT_FALSE(exec.landed());
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "land"}]})", exec)));
  // A walker 5 m away walking toward the point at 1 m/s (seen the whole time).
  const Flown r = fly(exec, v, 60.0, [&](double) {
    const double x = 5.0 - v.time();
    v.setTracks({person(1, {x, 0.0}, {-1, 0}, v.time())});
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_TRUE(exec.landed());
  const MissionEvent* moved = r.find("landing_moved");
  ASSERT_NE(moved, nullptr);
  EXPECT_NE(moved->message.find("predicted there"), std::string::npos) << moved->message;
  const Eigen::Vector2d at = v.state().position_m.head<2>();
  EXPECT_GE(std::abs(at.y()), GroundParams{}.clear_radius_m);  // off the walker's line
  EXPECT_LE(at.norm(), GroundParams{}.land_search_radius_m + 1e-9);
  EXPECT_NEAR(moved->data.value("x_m", 99.0), at.x(), 1e-6);
}

TEST(GroundPhases, ADescentIsAbortedWhenAPersonComesAndTriedAgainAfterThey) {
  FakeVehicle v(site(), {0, 0, 2.0});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "land"}]})", exec)));
  double lowest_while_near = 9.0, closest = 9.0;
  const Flown r = fly(exec, v, 90.0, [&](double t) {
    // Nobody until t = 1.5 s (half-way down), then a walker from 4 m at 1.2 m/s
    // straight through the point, gone after t = 10 s.
    if (t >= 1.5 && t < 10.0) {
      const double x = 4.0 - 1.2 * (t - 1.5);
      v.setTracks({person(1, {x, 0.0}, {-1.2, 0}, v.time())});
      const Eigen::Vector2d at = v.state().position_m.head<2>();
      closest = std::min(closest, (at - Eigen::Vector2d(x, 0.0)).norm());
      if ((at - Eigen::Vector2d(x, 0.0)).norm() < 1.2)
        lowest_while_near = std::min(lowest_while_near, v.state().position_m.z());
    } else {
      v.setTracks({});
    }
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const MissionEvent* abort = r.find("landing_aborted");
  ASSERT_NE(abort, nullptr);
  EXPECT_GT(abort->data.value("z_m", 0.0), 0.5);
  EXPECT_GE(lowest_while_near, GroundParams{}.abort_height_m - 0.3);  // up and out of their way
  // Aside, too: not in the way of someone taller than the abort height.
  EXPECT_GE(closest, GroundParams{}.clear_radius_m) << abort->message;
  EXPECT_GT(std::abs(abort->data.value("y_m", 0.0)), 0.5) << abort->message;
  EXPECT_TRUE(exec.landed());
}

TEST(GroundPhases, AnAbortedDescentThatCannotGetBackUpIsChosenAgainInGoodTime) {
  // Aborted low down (a walker from 3 m once the vehicle is below 0.35 m), and
  // then the planner does not fly it back up for a minute (flying, no
  // progress, as it held a vehicle on the floor for minutes): the landing is chosen
  // again after retreat_s from where the vehicle is, not waited on for ever.
  FakeVehicle v(site(), {0, 0, 1.2});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "land"}]})", exec)));
  double walker_from = -1.0, aborted_at = -1.0;
  const Flown r = fly(exec, v, 200.0, [&](double t) {
    if (walker_from < 0.0 && v.state().position_m.z() < 0.35) walker_from = t;
    const double since = walker_from < 0.0 ? -1.0 : t - walker_from;
    if (since >= 0.0 && since < 5.0)
      v.setTracks({person(1, {3.0 - 1.2 * since, 0.0}, {-1.2, 0}, v.time())});
    else
      v.setTracks({});
    if (aborted_at < 0.0 && v.manual() == false && walker_from >= 0.0) aborted_at = t;
    v.setStalled(aborted_at >= 0.0 && t - aborted_at < 60.0);
  });
  const MissionEvent* abort = r.find("landing_aborted");
  ASSERT_NE(abort, nullptr);
  EXPECT_LT(abort->data.value("z_m", 9.0), 0.4);
  ASSERT_GE(aborted_at, 0.0);
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_TRUE(exec.landed());
  EXPECT_LT(v.time() - aborted_at, GroundParams{}.retreat_s + 15.0);
}

TEST(GroundPhases, ALandingStepGivesUpAfterItsAttemptsHoveringHigh) {
  // A walker comes at the point every few seconds, each time from where the
  // vehicle is: every descent is aborted. (Straight back up each time: a
  // walker who comes at wherever the vehicle has gone would chase it aside
  // too; the step aside is asserted above.)
  auto walkers = [](FakeVehicle& v) {
    const double phase = std::fmod(v.time(), 6.0);
    const Eigen::Vector2d at = v.state().position_m.head<2>();
    if (phase > 0.5)
      v.setTracks(
          {person(1, at + Eigen::Vector2d(3.5 - 1.0 * (phase - 0.5), 0), {-1.0, 0}, v.time())});
    else
      v.setTracks({});
  };
  FakeVehicle v(site(), {0, 0, 1.2});
  ExecutorParams params;
  params.ground.land_attempts = 2;
  params.ground.land_wait_s = 1000.0;
  params.ground.abort_aside_gain_m = 1e9;
  MissionExecutor exec(v, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "land"}]})", exec)));
  const Flown r = fly(exec, v, 300.0, [&](double) { walkers(v); });
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("descents aborted"), std::string::npos)
      << exec.report().reason;
  EXPECT_EQ(r.count("landing_aborted"), 2);
  EXPECT_FALSE(exec.landed());
  EXPECT_GT(v.state().position_m.z(), 0.5);  // hovering, not sitting mid-descent low
}

}  // namespace
}  // namespace sf::skills

namespace sf::skills {
namespace {

TEST(GroundPhases, AScanStartsOffTheWayAPersonWasSeenWalking) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "hover", "duration_s": 8}, {"skill": "scan", "sweep_deg": 90}]})",
                                      exec)));
  double scan_y = 0.0;
  const Flown r = fly(exec, v, 60.0, [&](double t) {
    // During the hover a walker crosses under the vehicle along y = 0, from
    // x = 6 to x = -6 at 1.5 m/s, and is gone before the scan.
    if (t > 3.0 && t < 11.0)
      v.setTracks({person(1, {6.0 - 1.5 * (t - 3.0), 0.0}, {-1.5, 0}, v.time())});
    else
      v.setTracks({});
    if (std::string(exec.activity()) == "in_place" && exec.currentStep() == 2)
      scan_y = v.state().position_m.y();
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const MissionEvent* aside = r.find("standing_aside");
  ASSERT_NE(aside, nullptr);
  EXPECT_EQ(aside->skill, "scan");
  EXPECT_GE(std::abs(scan_y), GroundParams{}.walkway_clear_m - 1e-9);  // scanned off the way
}

}  // namespace
}  // namespace sf::skills
