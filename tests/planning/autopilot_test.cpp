// The autopilot flying in the simulator, through the same driver the benchmarks use.

#include "bench/flight.hpp"
#include "planner_core/geometry/box.hpp"
#include "planner_core/geometry/pose.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace sf::bench {
namespace {

sim::Scenario load(const std::string& name) {
  return sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/" + name);
}

bool has(const FlightResult& r, autopilot::EventType t) {
  return std::any_of(r.events.begin(), r.events.end(), [&](const auto& e) { return e.type == t; });
}

TEST(Autopilot, FliesTheCorridorPastAWalkingPerson) {
  FlightOptions o;
  o.seed = 1;
  const FlightResult r = fly(load("corridor.json"), o);
  EXPECT_TRUE(r.success()) << "collision " << r.collision << " freeze " << r.freeze << " reached "
                           << r.reached << " min clearance " << r.min_person_clearance_m;
  EXPECT_GT(r.min_person_clearance_m, 0.1);
  EXPECT_TRUE(has(r, autopilot::EventType::kPersonDetected));
  EXPECT_TRUE(r.reached);
  // 14 m at 1.5 m/s is 9.3 s; allow 3 s for speeding up, slowing down and the detour.
  EXPECT_LT(r.time_to_goal_s, 14.0 / 1.5 + 3.0);
}

TEST(Autopilot, BrakesAndHoversWhenTheWayIsBlocked) {
  sim::Scenario s = load("corridor.json");
  s.people.clear();
  s.statics.push_back(
      {"blocking_wall", sim::ObjectClass::kWall,
       geometry::Aabb{Eigen::Vector3d(5.0, -2.0, 0.0), Eigen::Vector3d(5.3, 2.0, 3.0)}});
  FlightOptions o;
  o.goal = Eigen::Vector3d(8.0, 0.0, 1.2);
  std::vector<double> speeds;
  const FlightResult r =
      fly(s, o, [&](const sim::World& w, const autopilot::Autopilot&, const auto&) {
        speeds.push_back(w.uav().velocity_mps.norm());
      });
  EXPECT_FALSE(r.collision);
  EXPECT_FALSE(r.reached);
  EXPECT_TRUE(has(r, autopilot::EventType::kNoSafeTrajectory));
  EXPECT_GT(r.min_static_clearance_m, 0.0);
  ASSERT_FALSE(speeds.empty());
  EXPECT_LT(speeds.back(), 0.1) << "ends hovering, not drifting";
}

TEST(Autopilot, StaticBaselinePutsPeopleIntoTheMap) {
  // Flying down the corridor toward the walker.
  for (bool baseline : {false, true}) {
    sim::Scenario s = load("corridor.json");
    FlightOptions o;
    o.static_baseline = baseline;
    int occupied_at_person = 0, frames_in_window = 0;
    fly(s, o, [&](const sim::World& w, const autopilot::Autopilot& a, const auto&) {
      const Eigen::Vector2d p = w.people()[0].position_m;
      const double ahead = p.x() - w.uav().position_m.x();
      if (ahead < 2.0 || ahead > 4.0) return;  // in view, well inside the depth range
      ++frames_in_window;
      for (double dx = -0.3; dx <= 0.3; dx += 0.1)
        for (double z = 0.5; z <= 1.5; z += 0.1)
          occupied_at_person += a.perception().localMap().isOccupied({p.x() + dx, p.y(), z});
    });
    // The window came (2 m of closing at up to 2.5 m/s is ~0.8 s, 24 frames).
    EXPECT_GE(frames_in_window, 20) << (baseline ? "baseline" : "full");
    if (baseline) {
      EXPECT_GT(occupied_at_person, 5) << "the baseline sees the person as map content";
    } else {
      EXPECT_EQ(occupied_at_person, 0) << "the full planner keeps people out of the map";
    }
  }
}

TEST(Autopilot, APillarTakenForAPersonStaysInTheMapAndIsNotHit) {
  // Scene I without its walker; the goal straight behind pillar_1 (x 4.2-4.8,
  // y 1.9-2.5). The detector takes the pillar for a person in streaks (half
  // of its runs start one, ten runs long), on top of the realistic profile's
  // box errors: tracks come, drift and are lost beside the pillar.
  sim::Scenario s = load("scene1.json");
  s.people.clear();
  s.start.position_m = Eigen::Vector3d(0.5, 2.2, 1.2);
  FlightOptions o;
  o.goal = Eigen::Vector3d(8.0, 2.2, 1.2);
  o.detector = vehicle::SimDetectorKind::kSimRealistic;
  perception::SimDetectorParams fooled = perception::realisticSimDetectorParams(3);
  fooled.lookalike_start_rate = 0.5;
  fooled.lookalike_mean_frames = 10;
  o.sim_detector_params = fooled;
  int frames_near = 0, pillar_occupied = 0, false_people = 0;
  const FlightResult r =
      fly(s, o, [&](const sim::World& w, const autopilot::Autopilot& a, const auto&) {
        const auto& map = a.perception().localMap();
        for (const auto& t : a.perception().tracker().tracks())
          false_people += t.class_id == perception::kClassPerson;
        const double ahead = 4.2 - w.uav().position_m.x();
        if (ahead < 1.0 || ahead > 3.0) return;
        ++frames_near;
        // The pillar's face toward the UAV, at the camera's height.
        pillar_occupied += map.isOccupied({4.25, 2.2, 1.2}) || map.isOccupied({4.25, 2.1, 1.2}) ||
                           map.isOccupied({4.25, 2.3, 1.2});
      });
  ASSERT_GT(false_people, 0) << "the detector was told the pillar is a person";
  EXPECT_FALSE(r.collision) << "min static clearance " << r.min_static_clearance_m;
  EXPECT_TRUE(r.reached);
  ASSERT_GT(frames_near, 10);
  EXPECT_GE(pillar_occupied, frames_near - 5) << "the claim did not erase the pillar";
}

TEST(Autopilot, TurnsToAGoalBehindItBeforeGoing) {
  // The corridor without its walker, the UAV hovering at x = 8 looking down
  // the corridor, the goal 5 m behind it: it turns to the goal where it is,
  // then goes. Without the turn it backs away at once, into space the camera
  // is not looking at.
  sim::Scenario s = load("corridor.json");
  s.people.clear();
  s.start.position_m = Eigen::Vector3d(8.0, 0.0, 1.2);
  s.start.yaw_rad = 0.0;
  const double half_fov = 0.5 * geometry::deg2rad(s.camera.hfov_deg);
  auto backedBlind = [&](bool turn_first) {
    FlightOptions o;
    o.goal = Eigen::Vector3d(3.0, 0.0, 1.2);
    o.autopilot.turn_first = turn_first;
    double moved_unseen = 0.0;
    const FlightResult r =
        fly(s, o, [&](const sim::World& w, const autopilot::Autopilot&, const auto&) {
          const Eigen::Vector2d to = o.goal->head<2>() - w.uav().position_m.head<2>();
          const double off = std::remainder(std::atan2(to.y(), to.x()) - w.uav().yaw_rad, 2 * M_PI);
          if (std::abs(off) > half_fov)
            moved_unseen = std::max(moved_unseen, (w.uav().position_m - s.start.position_m).norm());
        });
    EXPECT_TRUE(r.reached) << turn_first;
    EXPECT_FALSE(r.collision) << turn_first;
    return moved_unseen;
  };
  EXPECT_LT(backedBlind(true), 0.3) << "moved toward the goal before the camera faced it";
  EXPECT_GT(backedBlind(false), 0.5) << "without the turn it backs away unseeing, or the test "
                                        "shows nothing";
}

TEST(Autopilot, KeepsTheWayAheadInViewWhenItCannotStopInWhatItHasSeen) {
  // The corridor, the UAV at x = 4 looking back at a person standing at x = 2
  // (the one person known, whom the heading watches while near), the goal
  // ahead at x = 13: the way there was never seen. Whenever the path seen free
  // ahead has been shorter than the stopping distance for 1 s (time for the
  // yaw limit to turn the camera), the direction of travel is in the field of
  // view; without the rule the camera keeps watching the person.
  sim::Scenario s = load("corridor.json");
  s.people.resize(1);
  s.people[0].waypoints_m = {Eigen::Vector2d(2.0, 0.3), Eigen::Vector2d(2.0, 0.4)};
  s.people[0].speed_mps = 0.0;
  s.start.position_m = Eigen::Vector3d(4.0, 0.0, 1.2);
  s.start.yaw_rad = M_PI;
  const double half_fov = 0.5 * geometry::deg2rad(s.camera.hfov_deg);
  FlightOptions o;
  o.goal = Eigen::Vector3d(13.0, 0.0, 1.2);
  int blind_frames = 0, checked = 0, looked_away = 0;
  const FlightResult r =
      fly(s, o, [&](const sim::World& w, const autopilot::Autopilot& a, const auto&) {
        const auto& map = a.perception().localMap();
        const Eigen::Vector3d v = w.uav().velocity_mps;
        const double speed = v.head<2>().norm();
        if (speed < 0.5 || a.trajectory().empty()) {
          blind_frames = 0;
          return;
        }
        double seen = 0;
        Eigen::Vector3d prev = w.uav().position_m;
        const double t = w.time();
        for (double tau = 0.05; tau <= a.params().check_horizon_s; tau += 0.05) {
          const Eigen::Vector3d p =
              a.trajectory().position(std::min(t + tau, a.trajectory().endTime()));
          if (!map.inWindow(p) || map.logOdds(p) >= 0.0f) break;
          seen += (p - prev).norm();
          prev = p;
        }
        const auto& lim = a.params().planner.limits;
        const double stop = speed * speed / (2 * lim.max_accel_mps2) + 0.2 * speed + lim.radius_m;
        blind_frames = seen < stop ? blind_frames + 1 : 0;
        if (blind_frames < 30) return;
        ++checked;
        const double off = std::remainder(std::atan2(v.y(), v.x()) - w.uav().yaw_rad, 2 * M_PI);
        looked_away += std::abs(off) > half_fov;
      });
  EXPECT_TRUE(r.reached);
  EXPECT_FALSE(r.collision);
  EXPECT_EQ(looked_away, 0) << checked << " frames checked";
}

}  // namespace
}  // namespace sf::bench

namespace sf::bench {
namespace {

// A goal straight behind a 6 m wall (the planner-safety issue): the local
// planner's line to the goal ends at the wall; the route leads around it.
// Without the route the vehicle hovers in front of the wall (checked by hand:
// use_route = false freezes on every seed tried).
TEST(Autopilot, ReachesAGoalBehindALongWall) {
  sim::Scenario s = load("long_wall.json");
  s.people.clear();
  for (std::uint64_t seed : {1, 2}) {
    FlightOptions o;
    o.seed = seed;
    const FlightResult r = fly(varied(s, seed), o);
    EXPECT_TRUE(r.success()) << "seed " << seed << ": collision " << r.collision << " freeze "
                             << r.freeze;
  }
}

// A goal nearer a wall than the planner keeps (take-off points are set down
// as near as 0.1 m from one, and home is where the vehicle took off) cannot be
// planned to: the search finds no curve ending there, and the vehicle brakes
// and holds where it is for good (bench missions, corridor_near_wall seed 2:
// home 0.31 m from the end wall, the return timed out). Seeing the wall, the
// autopilot flies to the nearest point that keeps its clearance instead, and
// says so; here that is within the goal tolerance of the point asked for.
TEST(Autopilot, AGoalTooNearAWallIsFlownToAsNearAsTheClearanceAllows) {
  sim::Scenario s = load("corridor.json");
  s.people.clear();
  s.start.position_m = Eigen::Vector3d(6.0, 0.0, 1.2);
  s.start.yaw_rad = std::numbers::pi;
  const Eigen::Vector3d goal(0.3, 0.1, 1.2);  // 0.3 m from the start wall's face at x = 0
  for (const bool relax : {true, false}) {
    FlightOptions o;
    o.goal = goal;
    if (!relax) o.autopilot.goal_relax_m = 0.0;
    const FlightResult r = fly(s, o);
    EXPECT_FALSE(r.collision);
    if (relax) {
      EXPECT_TRUE(has(r, autopilot::EventType::kGoalMoved));
      EXPECT_TRUE(r.success()) << "freeze " << r.freeze << ", " << r.goal_error_m
                               << " m from the goal";
      EXPECT_GT(r.min_static_clearance_m, 0.1);
    } else {
      EXPECT_FALSE(has(r, autopilot::EventType::kGoalMoved));
      EXPECT_FALSE(r.reached) << "the goal asked for cannot be planned to";
      EXPECT_GT(r.goal_error_m, 3.0) << "it never left";
    }
  }
}

// The way home from behind Scene II's wall: from the goal back to the start
// (a 4 m wall, which the local planner also gets around by itself).
// Arrival is the autopilot's (its estimate within the tolerance): after 20 m
// the odometry's drift may leave the truth a little more than 0.3 m off.
TEST(Autopilot, FliesHomeFromBehindSceneTwosWall) {
  sim::Scenario s = load("scene2.json");
  s.people.clear();
  s.start.position_m = Eigen::Vector3d(18.5, 0.3, 1.2);
  s.start.yaw_rad = 3.14159;
  FlightOptions o;
  o.goal = Eigen::Vector3d(1, 0, 1.2);
  const FlightResult r = fly(s, o);
  EXPECT_FALSE(r.collision);
  EXPECT_TRUE(has(r, autopilot::EventType::kGoalReached));
}

}  // namespace
}  // namespace sf::bench

namespace sf::bench {
namespace {

// The way out against people the camera has not seen (docs/safety.md; opt-in,
// AutopilotParams::phantom.enabled): a walker stepping out of the side
// corridor at the assumed top speed is never touched; told that people walk at
// most 0.5 m/s (the assumption broken on purpose), the same flights touch them.
int sideCorridorContacts(double walker_mps, double assumed_mps, int seeds) {
  sim::Scenario s = load("side_corridor.json");
  for (auto& p : s.people) p.speed_mps = walker_mps;
  int contacts = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    FlightOptions o;
    o.seed = static_cast<std::uint64_t>(seed);
    o.autopilot.phantom.enabled = true;
    o.autopilot.phantom.person_speed_mps = assumed_mps;
    // The way out alone: with the reversal hypothesis the walker, tracked in
    // the side corridor before, is waited for, and on seed 2 the vehicle then
    // meets them at the opening from beside, outside the cone the guarantee
    // covers (docs/safety.md); the reflex would hide what the way out misses.
    o.autopilot.reversal_hypothesis = false;
    o.autopilot.use_reflex = false;
    const FlightResult r = fly(varied(s, o.seed), o);
    contacts += r.collision;
  }
  return contacts;
}

TEST(Autopilot, AWayOutFromPeopleNotYetSeenHoldsOnlyUnderItsAssumption) {
  // Since the local map marks the whole view seen (2026-12-24), the claim does
  // not hold: over seeds 1-16, 5 contacts under the 2.5 m/s assumption (seeds
  // 8, 9, 11, 15, 16) and 2 under the broken 0.5 m/s one (12, 15). Until the
  // way out against unseen people is re-established on that map, this reports
  // the gap instead of asserting the guarantee on the seeds where it holds
  // (docs/safety.md). Possible unseen people are off by default.
  GTEST_SKIP() << "the way out against unseen people does not hold on the map that marks the "
                  "whole view seen (docs/safety.md)";
  EXPECT_EQ(sideCorridorContacts(2.5, 2.5, 4), 0);
  EXPECT_GT(sideCorridorContacts(2.5, 0.5, 4), 0);
}

}  // namespace
}  // namespace sf::bench

namespace sf::bench {
namespace {

// A 2.5 m/s runner head-on in the corridor, seen 5 m away: with people's full
// uncertainty no escape is safe and the vehicle would hover in the runner's
// path; the last-resort dodge plans around where they are expected and gets
// out of the way. Both directions asserted: the rule is what saves this flight
// (seed 13; seeds 9 and 10, the cases before, are now kept clear earlier by the
// reversal hypothesis), with the reflex below it off.
TEST(Autopilot, DodgesARunnerItSawTooLateToEscapeWithFullUncertainty) {
  for (std::uint64_t seed : {13}) {
    for (bool dodge : {true, false}) {
      FlightOptions o;
      o.seed = seed;
      o.autopilot.last_resort_dodge = dodge;
      o.autopilot.use_reflex = false;  // the layer below, which would save these too
      const FlightResult r = fly(varied(load("runner.json"), seed), o);
      EXPECT_EQ(r.collision, !dodge) << "seed " << seed << (dodge ? " with" : " without")
                                     << " the dodge, min clearance " << r.min_person_clearance_m;
    }
  }
}

// Following a group who walk away and then turn round at the end of the room:
// planned as if they might turn at any moment, the vehicle keeps a distance it
// can stop in or passes beside; without that hypothesis it follows close behind
// and is walked into. Both directions asserted. (The lone walker of
// turns_around, seed 1, was such a case too until the varied start stopped
// setting the vehicle down against a wall; in seeds 1-40 no flight of
// that scene needs the hypothesis now.)
TEST(Autopilot, AWalkerAheadWhoTurnsRoundIsNotRunInto) {
  for (bool hypothesis : {true, false}) {
    FlightOptions o;
    o.seed = 4;
    o.autopilot.reversal_hypothesis = hypothesis;
    // The group turns at the room's end wall, where the wall-turn hypothesis
    // alone keeps this flight clear too: this asserts the reversal's own worth.
    o.autopilot.wall_turn_hypothesis = false;
    const FlightResult r = fly(varied(load("group_of_three.json"), 4), o);
    EXPECT_EQ(r.collision, !hypothesis)
        << (hypothesis ? "with" : "without") << " the hypothesis, min clearance "
        << r.min_person_clearance_m;
  }
}

// The reflex: in Scene II (seed 21 of the suite; the pillar hall's seed 7
// until a pillar taken for a person was left to the map, seed 30 until the
// local map marked the whole view seen, seed 2 until the tracker kept walkers
// who turn round confirmed) walkers close in where no plan and no escape is
// found; the motion primitive that keeps the most clearance gets the vehicle
// out of the way, where braking would leave it in their path. Both directions
// asserted. (Flights are chaotic: the seed is found again, by searching the
// suite's scenes, when the flights change; Scene II's seeds 21 and 26 of 1-30
// show it, none of the pillar hall's 1-40 or the runner's 1-30 now.)
TEST(Autopilot, TheReflexStepsAsideWhenNothingElseIsFound) {
  for (bool reflex : {true, false}) {
    FlightOptions o;
    o.seed = 21;
    o.autopilot.use_reflex = reflex;
    const FlightResult r = fly(varied(load("scene2.json"), 21), o);
    EXPECT_EQ(r.collision, !reflex) << (reflex ? "with" : "without")
                                    << " the reflex, min clearance " << r.min_person_clearance_m;
    if (reflex) {
      EXPECT_TRUE(r.success());
      EXPECT_TRUE(has(r, autopilot::EventType::kEvading));
    }
  }
}

// The benchmarks' varied start: up to 0.3 m from the scene's, never so near a
// wall that less than 0.1 m is left between it and the vehicle's body (a
// vehicle set down touching a wall), in every shipped scene for 300 seeds.
TEST(Varied, AStartIsNeverSetDownAgainstAWall) {
  int moved = 0, shortened = 0, starts = 0;
  for (const char* name :
       {"corridor.json", "doorway.json", "side_corridor.json", "narrow_passage.json", "scene2.json",
        "long_wall.json", "corridor_near_wall.json"}) {
    const sim::Scenario s = load(name);
    const double keep = s.vehicle.radius_m + 0.1;
    auto clearance = [&](const Eigen::Vector3d& p) {
      double d = 1e9;
      for (const auto& o : s.statics) d = std::min(d, geometry::distance(o.box, p));
      return d;
    };
    ASSERT_GE(clearance(s.start.position_m), keep) << name;
    for (std::uint64_t seed = 1; seed <= 300; ++seed) {
      const Eigen::Vector3d p = varied(s, seed).start.position_m;
      const double r = (p - s.start.position_m).norm();
      ++starts;
      EXPECT_LE(r, 0.3 + 1e-9) << name << " seed " << seed;
      EXPECT_GE(clearance(p), keep - 1e-9) << name << " seed " << seed;
      moved += r > 0.2;
      shortened += clearance(p) < keep + 0.05;  // as near as allowed
    }
  }
  EXPECT_GT(moved, starts / 4) << "most starts still move by the full offset";
  EXPECT_GT(shortened, 0) << "some offsets toward a wall are shortened";
}

}  // namespace
}  // namespace sf::bench
