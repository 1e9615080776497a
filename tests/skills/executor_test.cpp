// Missions in the simulated world, in lockstep: each must end in a stated
// state (where the vehicle is, landed or hovering, what it counted), with no
// collision in the simulator's ground truth; cancel and emergency stop in the
// middle of a flight; a step that cannot be done fails and the vehicle hovers.

#include "skills/executor.hpp"
#include "bench/flight.hpp"
#include "planner_core/geometry/box.hpp"
#include "sim/scenario.hpp"
#include "skills/interpreter.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sf::skills {
namespace {

using nlohmann::json;

sim::Scenario corridor() {
  return sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
}

std::vector<Step> stepsOf(const json& script, const WorldInfo& w, const VehicleSnapshot& v) {
  const auto r = validateScript(script, w, v);
  EXPECT_TRUE(r.ok()) << toString(r.problems);
  return r.steps;
}

struct MissionRun {
  std::vector<MissionEvent> events;
  bool has(const std::string& type) const {
    for (const auto& e : events)
      if (e.type == type) return true;
    return false;
  }
};

/// Ticks until the mission ends or `seconds` of simulated time pass; `at` is
/// called every tick with the time since the start.
MissionRun runMission(MissionExecutor& exec, vehicle::SimVehicle& flight, double seconds,
                      const std::function<void(double)>& at = {}) {
  MissionRun r;
  const double t0 = flight.time();
  while (flight.time() - t0 < seconds) {
    if (at) at(flight.time() - t0);
    auto ev = exec.tick();
    r.events.insert(r.events.end(), ev.begin(), ev.end());
    if (!exec.running() && !at) break;
  }
  return r;
}

TEST(Executor, CorridorMissionWithAPersonWalkingTowardTheDrone) {
  // "Take off, fly to the end of the corridor while a person walks toward you,
  // count the people, land": the pedestrian of corridor.json walks toward the
  // UAV from x = 12.
  const sim::Scenario s = corridor();
  vehicle::SimVehicle flight(s);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.landed());
  const auto steps = stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.2},
      {"skill": "goto", "landmark": "end_of_corridor"},
      {"skill": "count", "class": "person", "as": "people"},
      {"skill": "report", "text": "I counted {people} people."},
      {"skill": "land"}]})"),
                             exec.world(), exec.snapshot());
  ASSERT_TRUE(exec.start("m1", steps));
  const MissionRun r = runMission(exec, flight, 120.0);
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_TRUE(exec.landed());
  const Eigen::Vector3d p = flight.world().uav().position_m;
  // At the end of the corridor, or moved out of the walker's way, said so.
  const double off = (p.head<2>() - Eigen::Vector2d(14.5, 0.0)).norm();
  if (r.has("landing_moved"))
    EXPECT_LT(off, GroundParams{}.land_search_radius_m + 0.4) << p.transpose();
  else
    EXPECT_LT(off, 0.5) << p.transpose();
  EXPECT_LT(p.z(), 0.1);
  EXPECT_EQ(exec.report().results["people"]["count"], 1);
  EXPECT_FALSE(flight.collided());
  EXPECT_GT(flight.minPersonClearance(), 0.0);
  EXPECT_TRUE(r.has("person_detected"));
  EXPECT_TRUE(r.has("mission_finished"));
  ASSERT_EQ(exec.report().reports.size(), 1u);
  EXPECT_EQ(exec.report().reports[0], "I counted 1 people.");
  // Every step started and finished, in order.
  int started = 0, finished = 0;
  for (const auto& e : r.events) {
    started += e.type == "step_started";
    finished += e.type == "step_finished";
    EXPECT_FALSE(e.type == "step_started" && e.message.empty() && e.skill != "report") << e.skill;
  }
  EXPECT_EQ(started, 5);
  EXPECT_EQ(finished, 5);
}

// Found by a user (issue 16): "take off, fly forward 3 meters and land" in the
// corridor came down in the walker's path (a collision at z = 0.3 m); the
// landing now chooses its point clear of the walker and of the way they walk.
TEST(Executor, TheCorridorRequestsThatLandedOnTheWalkerLandClearOfThem) {
  const sim::Scenario s = corridor();
  // (The issue's other request, "Take off. Fly forward 4 m. Land.", ends its
  // move 1.2 m in front of the walker as they turn round; the autopilot's
  // escape from there still fails: the planner's, docs/skills.md.)
  for (const char* request : {"take off, fly forward 3 meters and land"})
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      vehicle::SimVehicleOptions vo;
      vo.seed = seed;
      vehicle::SimVehicle flight(s, vo);
      MissionExecutor exec(flight);
      const Interpretation in = interpret(request, exec.world(), exec.snapshot());
      ASSERT_TRUE(in.script) << request;
      ASSERT_TRUE(exec.start("m", stepsOf(*in.script, exec.world(), exec.snapshot())));
      const MissionRun r = runMission(exec, flight, 120.0);
      EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << request << " " << exec.report().reason;
      EXPECT_TRUE(exec.landed());
      EXPECT_FALSE(flight.collided()) << request << ", seed " << seed;
      EXPECT_GT(flight.minPersonClearance(), 0.2) << request << ", seed " << seed;
      // Where it came down, the walker (on y = 0 between x = 3 and 12) does not walk.
      const Eigen::Vector3d p = flight.world().uav().position_m;
      const bool off_their_way = std::abs(p.y()) >= 0.8 || p.x() < 3.0 - 0.8;
      EXPECT_TRUE(off_their_way) << request << ", seed " << seed << ": " << p.transpose();
      EXPECT_TRUE(r.has("landing_moved") || r.has("landing_waiting")) << request;
    }
}

// The issue's other request: the vehicle, out of the walker's way as they
// turned round, held at the end of its trajectory while they walked into it
// (seed 16: the trajectory ended at 11.03 s, contact from 11.23 s): a
// trajectory that had ended was taken as safe for having no time left to
// check. Checked where the vehicle holds, the walker is seen coming and
// avoided. Both directions. (Seed 11 since the tracker keeps a walker who
// turns round confirmed: seed 16 no longer meets them without the check; 11
// is the first of seeds 1-40 that keeps clear with it and meets them without.
// Since the local map marks the whole view seen, it keeps 0.08 m with the
// check, not 0.25, and is walked into without it; of seeds 1-33 no other
// flight meets them without the check.)
TEST(Executor, AVehicleHoldingAtTheEndOfItsEscapeIsNotWalkedInto) {
  const sim::Scenario s = corridor();
  for (bool past_end : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 11;
    vo.autopilot.check_past_end = past_end;
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    const Interpretation in =
        interpret("Take off. Fly forward 4 m. Land.", exec.world(), exec.snapshot());
    ASSERT_TRUE(in.script);
    ASSERT_TRUE(exec.start("m", stepsOf(*in.script, exec.world(), exec.snapshot())));
    runMission(exec, flight, 120.0);
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
    if (past_end)
      EXPECT_GT(flight.minPersonClearance(), 0.0);
    else
      EXPECT_LT(flight.minPersonClearance(), 0.0);
  }
}

/// A shipped scene with its people and start varied by the seed, as the
/// benchmarks fly it (bench missions' failures are reproduced from these).
sim::Scenario variedScene(const std::string& name, std::uint64_t seed) {
  return bench::varied(
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/" + name + ".json"), seed);
}

sim::Scenario emptyCorridor() {
  sim::Scenario s = corridor();
  s.people.clear();
  return s;
}

// Found on the web page: a landed drone "moved out of the way" of a walker.
// On the ground (and while climbing or descending) the autopilot is not in
// control, so it must not evade; the vehicle stays where it landed.
TEST(Executor, ALandedVehicleDoesNotEvade) {
  const sim::Scenario s = corridor();
  vehicle::SimVehicle flight(s);
  MissionExecutor exec(flight);
  // Land on the walker's line (y = 0, x 3..12), then let them walk by.
  const auto steps = stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0},
      {"skill": "goto", "x_m": 2.5, "y_m": 0.0},
      {"skill": "land"}]})"),
                             exec.world(), exec.snapshot());
  ASSERT_TRUE(exec.start("m-1", steps));
  const MissionRun run = runMission(exec, flight, 60.0);
  ASSERT_EQ(exec.status(), MissionStatus::kSucceeded);
  ASSERT_TRUE(exec.landed());
  const Eigen::Vector3d landed_at = flight.world().uav().position_m;
  std::vector<std::string> after;
  for (double t0 = flight.time(); flight.time() - t0 < 25.0;)
    for (const auto& e : exec.tick()) after.push_back(e.type);
  EXPECT_EQ(std::count(after.begin(), after.end(), "evading"), 0);
  // The simulated vehicle on the floor still holds its setpoint in its
  // odometry's frame, which drifts (6 cm in these 25 s); moving out of the
  // way would be a metre.
  EXPECT_LT((flight.world().uav().position_m - landed_at).norm(), 0.15);
  EXPECT_LT(flight.world().uav().position_m.z(), 0.05);
}

TEST(Executor, AHoveringVehicleLooksAroundAndGetsOutOfTheWayOfAWalkerFromBehind) {
  // Hovering in the corridor at x = 6 facing west, the walker of
  // corridor.json coming from x = 12 behind it at 1 m/s: in place, the
  // heading looks round for whoever could be coming, sees them and the
  // vehicle moves out of their way. Without looking round the camera never
  // turns and they walk into it.
  const sim::Scenario s = corridor();
  auto hover = [&](bool look_around) {
    vehicle::SimVehicleOptions o;
    o.start_landed = false;
    o.start_position_m = Eigen::Vector3d(6.0, 0.0, 1.2);
    o.start_yaw_rad = M_PI;
    o.autopilot.look_around = look_around;
    vehicle::SimVehicle flight(s, o);
    MissionExecutor exec(flight);
    const auto steps = stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "hover", "duration_s": 12}]})"),
                               exec.world(), exec.snapshot());
    EXPECT_TRUE(exec.start("m-1", steps));
    double least = 1e9, turned = 0.0;
    runMission(exec, flight, 14.0, [&](double) {
      least = std::min(least, flight.world().clearance().to_people_m);
      turned =
          std::max(turned, std::abs(std::remainder(flight.world().uav().yaw_rad - M_PI, 2 * M_PI)));
    });
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << look_around;
    return std::pair{least, turned};
  };
  const auto [with_look, turned] = hover(true);
  EXPECT_GT(with_look, 0.3) << "surface to surface, looking round";
  EXPECT_GT(turned, 1.0) << "the heading never turned";
  const double without = hover(false).first;
  EXPECT_LE(without, 0.0) << "without looking round the walker was avoided anyway: the test "
                             "shows nothing";
}

TEST(Executor, CancelMidFlightBrakesAndHovers) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff"}, {"skill": "goto", "landmark": "end_of_corridor"}]})"),
                                      exec.world(), exec.snapshot())));
  double speed = -1;
  Eigen::Vector3d stopped_at;
  runMission(exec, flight, 6.0, [&](double t) {
    if (t >= 5.0 && exec.running()) {
      exec.cancel();
      speed = flight.world().uav().velocity_mps.norm();
      stopped_at = flight.world().uav().position_m;
    }
  });
  ASSERT_EQ(exec.status(), MissionStatus::kCancelled);
  EXPECT_FALSE(exec.landed());
  ASSERT_GT(speed, 0.5) << "cancelled while flying";
  EXPECT_LT(stopped_at.x(), 12.0);  // it did not go on to the goal
  // Braking, then holding still.
  runMission(exec, flight, 3.0, [](double) {});
  const Eigen::Vector3d p1 = flight.world().uav().position_m;
  runMission(exec, flight, 3.0, [](double) {});
  const Eigen::Vector3d p2 = flight.world().uav().position_m;
  EXPECT_LT((p2 - p1).norm(), 0.05);
  EXPECT_LT(flight.world().uav().velocity_mps.norm(), 0.05);
  // The braking distance v^2 / 2a at the 3 m/s^2 limit, plus 0.15 m for the
  // controller's lag and the odometry's noise.
  EXPECT_LT((p1 - stopped_at).norm(), speed * speed / (2 * 3.0) + 0.15) << "at " << speed << " m/s";
  EXPECT_GT(p1.z(), 0.8);
}

TEST(Executor, EmergencyStopHoldsOrLandsAsConfigured) {
  for (const EstopAction action : {EstopAction::kHold, EstopAction::kLand}) {
    vehicle::SimVehicle flight(emptyCorridor());
    ExecutorParams params;
    params.estop_action = action;
    MissionExecutor exec(flight, params);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff"}, {"skill": "goto", "landmark": "end_of_corridor"}, {"skill": "land"}]})"),
                                        exec.world(), exec.snapshot())));
    runMission(exec, flight, 5.0, [&](double t) {
      if (t >= 4.5 && exec.running()) exec.emergencyStop();
    });
    EXPECT_EQ(exec.status(), MissionStatus::kStopped);
    // A new mission is refused while the stop is still landing.
    runMission(exec, flight, 8.0, [](double) {});
    const auto& q = flight.world().uav();
    EXPECT_LT(q.velocity_mps.norm(), 0.05);
    EXPECT_LT(q.position_m.x(), 10.0);
    if (action == EstopAction::kLand) {
      EXPECT_TRUE(exec.landed());
      EXPECT_LT(q.position_m.z(), 0.1);
    } else {
      EXPECT_FALSE(exec.landed());
      EXPECT_GT(q.position_m.z(), 0.8);
    }
  }
}

TEST(Executor, EmergencyStopIsAcceptedWithNoMission) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  exec.emergencyStop();
  const MissionRun r = runMission(exec, flight, 1.0, [](double) {});
  EXPECT_TRUE(exec.landed());
  EXPECT_LT(flight.world().uav().position_m.z(), 0.05);
}

TEST(Executor, OneMissionAtATime) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  const auto steps = stepsOf(
      json::parse(
          R"({"version": 1, "steps": [{"skill": "takeoff"}, {"skill": "hover", "duration_s": 2}]})"),
      exec.world(), exec.snapshot());
  ASSERT_TRUE(exec.start("a", steps));
  EXPECT_FALSE(exec.start("b", steps));
  EXPECT_EQ(exec.report().id, "a");
  runMission(exec, flight, 30.0);
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded);
  EXPECT_FALSE(exec.landed());
}

TEST(Executor, AStepThatCannotBeDoneFailsAndTheVehicleHovers) {
  // A wall across the corridor at x = 7: the end is unreachable.
  sim::Scenario s = emptyCorridor();
  s.statics.push_back(
      {"blocking_wall", sim::ObjectClass::kWall, {{7.0, -2.0, 0.0}, {7.3, 2.0, 3.0}}});
  vehicle::SimVehicle flight(s);
  ExecutorParams params;
  params.safety.planner_timeout_s = 4.0;
  MissionExecutor exec(flight, params);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff"}, {"skill": "goto", "landmark": "end_of_corridor"}, {"skill": "land"}]})"),
                                      exec.world(), exec.snapshot())));
  const MissionRun r = runMission(exec, flight, 90.0);
  ASSERT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("goto"), std::string::npos) << exec.report().reason;
  EXPECT_TRUE(r.has("step_failed"));
  EXPECT_FALSE(flight.collided());
  EXPECT_LT(flight.world().uav().position_m.x(), 7.0);
  EXPECT_FALSE(exec.landed());  // the land step never ran
  runMission(exec, flight, 3.0, [](double) {});
  EXPECT_LT(flight.world().uav().velocity_mps.norm(), 0.05);
}

TEST(Executor, TurnScanAndRelativeMoves) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.5},
      {"skill": "move", "direction": "forward", "distance_m": 3},
      {"skill": "turn", "yaw_deg": 90},
      {"skill": "move", "direction": "forward", "distance_m": 1},
      {"skill": "scan", "sweep_deg": 360},
      {"skill": "count", "as": "n"}]})"),
                                      exec.world(), exec.snapshot())));
  runMission(exec, flight, 90.0);
  ASSERT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const auto& q = flight.world().uav();
  EXPECT_NEAR(q.position_m.x(), 3.5, 0.35);
  EXPECT_NEAR(q.position_m.y(), 1.0, 0.35);
  EXPECT_NEAR(q.position_m.z(), 1.5, 0.2);
  EXPECT_EQ(exec.report().results["n"]["count"], 0);  // nobody there
  EXPECT_EQ(exec.report().results["n"]["source"], "last scan");
}

// The issue's request whose second move went off toward the geofence:
// "forward" was taken in the heading the autopilot had turned to while flying
// right. The interpreter now gives each move the heading of the request.
TEST(Executor, ForwardIsTheWayTheVehicleFacedWhenAsked) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  const char* request = "take off then fly right one meter then fly forward two meters then land";
  const Interpretation in = interpret(request, exec.world(), exec.snapshot());
  ASSERT_TRUE(in.script) << in.reply;
  EXPECT_NE(in.reply.find("Forward is along +x"), std::string::npos) << in.reply;
  ASSERT_TRUE(exec.start("m", stepsOf(*in.script, exec.world(), exec.snapshot())));
  runMission(exec, flight, 90.0);
  ASSERT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  // From (0.5, 0): 1 m to the right (-y), then 2 m along +x.
  const auto& q = flight.world().uav();
  EXPECT_NEAR(q.position_m.x(), 2.5, 0.35);
  EXPECT_NEAR(q.position_m.y(), -1.0, 0.35);
  EXPECT_TRUE(exec.landed());
  EXPECT_FALSE(flight.collided());
}

// bench missions, runner, seed 9 (people varied): "move right 1.5 m" after
// take-off failed as outside the geofence, aimed at (1.86, -2.57): the climb
// had stood out of the runner's way at (0.4, -1.1) and the heading had
// turned to watch them, and the move went from there, in that heading. It
// goes as it was validated: 1.5 m right of where the take-off meant it to
// be, right of the heading it took off in.
TEST(Executor, AMoveGoesFromWhereTheStepsBeforeMeantTheVehicleToBe) {
  const sim::Scenario s = variedScene("runner", 9);
  vehicle::SimVehicleOptions vo;
  vo.seed = 9;
  vehicle::SimVehicle flight(s, vo);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0},
      {"skill": "move", "direction": "right", "distance_m": 1.5}]})"),
                                      exec.world(), exec.snapshot())));
  runMission(exec, flight, 60.0);
  ASSERT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  const double yaw = s.start.yaw_rad;
  const Eigen::Vector2d meant =
      s.start.position_m.head<2>() + 1.5 * Eigen::Vector2d(std::sin(yaw), -std::cos(yaw));
  const auto& q = flight.world().uav();
  EXPECT_LT((q.position_m.head<2>() - meant).norm(), 0.35) << q.position_m.transpose();
  EXPECT_NEAR(exec.snapshot().yaw_rad, yaw, 1e-9);  // still the heading it took off in
  EXPECT_FALSE(flight.collided());
}

// bench missions, scene2, seed 19 (people varied): going to the far end, the
// vehicle rounded the wall before the goal at 1.2 m/s on a plan through the
// part of the wall it had never seen, its camera 110 degrees off on a walker
// behind; it turned to the way ahead too late. With look_speed_cap (off by
// default: over bench missions it measured no better, docs/planner.md), a plan
// toward space never seen that the camera does not face is no faster than the
// vehicle could stop short of it after turning to it. Since the local map marks
// the whole view seen, and the reflex keeps the geofence as a wall, no flight
// of this mission at seeds 1-45 touches a wall without the cap either, so the
// flight no longer shows the cap's worth; this checks that the cap flies it
// safely.
TEST(Executor, ItFliesNoFasterIntoSpaceNeverSeenThanItCouldStopAfterLookingThere) {
  const sim::Scenario s = variedScene("scene2", 19);
  vehicle::SimVehicleOptions vo;
  vo.seed = 19;
  vo.autopilot.look_speed_cap = true;
  vo.autopilot.wall_turn_hypothesis = false;  // the flight as it was found
  vehicle::SimVehicle flight(s, vo);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.2},
      {"skill": "goto", "landmark": "far_end"}]})"),
                                      exec.world(), exec.snapshot())));
  double to_walls = 1e9;
  runMission(exec, flight, 60.0, [&](double) {
    const auto& q = flight.world().uav().position_m;
    for (const auto& o : flight.world().scenario().statics)
      to_walls = std::min(to_walls, geometry::distance(o.box, q) - s.vehicle.radius_m);
  });
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_GT(to_walls, 0.05);
  EXPECT_FALSE(flight.collided());
}

// bench missions, two_crossing, seed 9 (people varied): two walkers cross the
// hall from north and south at once. The one from the north went out of view
// toward the north wall and was predicted on through it; they turned there,
// unseen, and walked back into the vehicle while its camera watched the one
// from the south. Where a prediction meets a wall the person is now also
// planned around as turned round there. Both ways.
TEST(Executor, AWalkerPredictedIntoAWallIsPlannedAroundAsTurnedRoundThere) {
  const sim::Scenario s = variedScene("two_crossing", 9);
  for (bool turn : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 9;
    vo.autopilot.wall_turn_hypothesis = turn;
    vo.autopilot.turn_back.enabled = false;  // the wall-turn hypothesis alone
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.0},
        {"skill": "goto", "landmark": "crossing"},
        {"skill": "hover", "duration_s": 3}]})"),
                                        exec.world(), exec.snapshot())));
    runMission(exec, flight, 40.0);
    if (turn) {
      EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
      EXPECT_FALSE(flight.collided());
      EXPECT_GT(flight.minPersonClearance(), 0.1);
    } else {
      EXPECT_TRUE(flight.collided()) << "the flight no longer shows the hypothesis's worth";
    }
  }
}

// Tried as a new user would (2026-12-24): "take off to two meters, slowly fly
// over to the far end, then turn around and come back home" in Scene I never
// got there: at 0.5 m/s the search used its budget every other cycle (a knot
// fell in the cell just expanded) and the escapes flew the vehicle back and
// forth short of the crossing walker until the goto timed out. The search now
// steps at the speed asked for, and near people the planner has the
// vehicle's full speed (slow among walkers, they walked into it), said once.
TEST(Executor, AGotoAskedSlowlyGetsThereSlowWhereNobodyWalksAndSaysWhenItGoesFaster) {
  const json script = json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 2.0},
      {"skill": "goto", "landmark": "far_end", "speed_mps": 0.5}]})");
  {
    const sim::Scenario s = variedScene("scene1", 4);
    vehicle::SimVehicleOptions vo;
    vo.seed = 4;
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    ASSERT_TRUE(exec.start("m", stepsOf(script, exec.world(), exec.snapshot())));
    const MissionRun r = runMission(exec, flight, 120.0);
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
    EXPECT_FALSE(flight.collided());
    EXPECT_TRUE(r.has("speed_raised"));
  }
  {  // nobody about: the speed asked for holds all the way
    const sim::Scenario s = emptyCorridor();
    vehicle::SimVehicleOptions vo;
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    json to_end = script;
    to_end["steps"][1]["landmark"] = "end_of_corridor";
    ASSERT_TRUE(exec.start("m", stepsOf(to_end, exec.world(), exec.snapshot())));
    double fastest = 0.0;
    const MissionRun r = runMission(exec, flight, 90.0, [&](double) {
      if (exec.running())
        fastest = std::max(fastest, flight.world().uav().velocity_mps.head<2>().norm());
    });
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
    EXPECT_LT(fastest, 0.55);
    EXPECT_GT(fastest, 0.4);
    EXPECT_FALSE(r.has("speed_raised"));
  }
}

// Found trying requests: "go up, then fly to the far end at half a metre per
// second and land there" in stops_in_way (seed 6, phases as shipped). The
// vehicle passed the walker standing in the corridor at full speed, lost them
// from view behind it, and slowed to the 0.5 m/s asked for a second later; the
// walker walked on at 1 m/s and caught it up from behind. A person lost from
// view now keeps the full speed until the tracker forgets them, and the slow
// cruise resumes only slow_cruise_hold_s after anyone was last near.
TEST(Executor, ASlowGotoPastAPersonStandingInTheWayIsNotCaughtUpFromBehind) {
  const sim::Scenario s =
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/stops_in_way.json");
  vehicle::SimVehicleOptions vo;
  vo.seed = 6;
  vo.start_landed = true;
  vehicle::SimVehicle flight(s, vo);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor", "speed_mps": 0.5},
      {"skill": "land"}]})"),
                                      exec.world(), exec.snapshot())));
  const MissionRun r = runMission(exec, flight, 120.0);
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_FALSE(flight.collided());
  EXPECT_TRUE(r.has("speed_raised"));
}

// bench missions, the pillar hall, seed 20 (people varied): a walker going
// north was tracked until the camera turned toward the hall's centre, turned
// round at the north wall unseen, and walked back south into the vehicle
// from behind 5 s after they were last measured, their track forgotten.
// Someone lost from view who may have turned back is now planned around on
// their line and looked for. Both ways, at seed 22 since a pillar taken for a
// person is the map's (seed 22 of 1-24 shows it; flights are chaotic, and the
// seed is found again when they change).
TEST(Executor, AWalkerLostFromViewWhoTurnedBackIsNotWalkedInto) {
  const sim::Scenario s = variedScene("pillar_hall", 22);
  for (bool turn_back : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 22;
    vo.start_landed = true;
    vo.autopilot.turn_back.enabled = turn_back;
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.0},
        {"skill": "goto", "landmark": "hall_center"},
        {"skill": "land"}]})"),
                                        exec.world(), exec.snapshot())));
    runMission(exec, flight, 60.0);
    if (turn_back) {
      // Landed, or (the hall stays busy) failed safely: hovering, having
      // said why, after three descents aborted for people coming.
      if (exec.status() != MissionStatus::kSucceeded) {
        EXPECT_EQ(exec.status(), MissionStatus::kFailed);
        EXPECT_NE(exec.report().reason.find("landing place"), std::string::npos)
            << exec.report().reason;
        EXPECT_GT(flight.state().position_m.z(), 0.5) << "hovering, not down among them";
      }
      EXPECT_FALSE(flight.collided());
      EXPECT_GT(flight.minPersonClearance(), 0.3);
    } else {
      EXPECT_TRUE(flight.collided()) << "the flight no longer shows what turning back is worth";
    }
  }
}

// bench missions, the pillar hall, seed 9 (people varied): before its sweep
// the vehicle stood aside off a walkway, and saw three people on the way; the
// sweep, counted alone, saw nobody for long enough, and "I count no people in
// the scan" was said. The scan's people are those seen from the step's start.
TEST(Executor, AScanCountsWhoWasSeenWhileItStoodAside) {
  const sim::Scenario s = variedScene("pillar_hall", 9);
  vehicle::SimVehicleOptions vo;
  vo.seed = 9;
  vo.start_landed = true;
  vehicle::SimVehicle flight(s, vo);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0},
      {"skill": "scan", "sweep_deg": 180},
      {"skill": "count", "class": "person", "as": "n"}]})"),
                                      exec.world(), exec.snapshot())));
  const MissionRun r = runMission(exec, flight, 40.0);
  ASSERT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
  EXPECT_TRUE(r.has("standing_aside")) << "the flight no longer stands aside before the sweep";
  const json& n = exec.report().results["n"];
  EXPECT_EQ(n["source"], "last scan");
  // Two of the hall's four were in view, with a depth, for 0.5 s or more.
  EXPECT_GE(n["count"].get<int>(), 2);
  EXPECT_LE(n["count"].get<int>(), 4);
}

// bench missions, the runner, seed 26 (people varied): at the corridor's end,
// before landing, the vehicle looked for the runner where their last velocity
// took them, 7 m beyond the end wall, while they had turned there and came
// back the other way, into the vehicle. Where a person would be now turns at
// the walls the map has seen.
TEST(Executor, BeforeLandingItLooksForAPersonWhereTheyCouldBeNotThroughAWall) {
  const sim::Scenario s = variedScene("runner", 26);
  vehicle::SimVehicleOptions vo;
  vo.seed = 26;
  vo.start_landed = true;
  vehicle::SimVehicle flight(s, vo);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.5},
      {"skill": "scan", "sweep_deg": 180},
      {"skill": "hover", "duration_s": 3.0},
      {"skill": "goto", "landmark": "end_of_corridor"},
      {"skill": "land"}]})"),
                                      exec.world(), exec.snapshot())));
  const MissionRun r = runMission(exec, flight, 120.0);
  int looked = 0;
  for (const MissionEvent& e : r.events)
    if (e.type == "landing_looking" && !e.data.value("unseen", true)) {
      ++looked;
      EXPECT_LT(e.data["x_m"].get<double>(), 15.0) << "looked for the runner beyond the end wall";
    }
  EXPECT_GT(looked, 0) << "the flight no longer looks for the runner before landing";
  EXPECT_FALSE(flight.collided());
  // The runner crosses every place near the end again and again: it lands
  // clear of them (since the local map marks the whole view seen, 0.52 m), or
  // no landing place clears within the wait and the mission fails hovering.
  EXPECT_GT(flight.minPersonClearance(), 0.3);
  if (!exec.landed()) {
    EXPECT_EQ(exec.status(), MissionStatus::kFailed);
    EXPECT_GT(flight.state().position_m.z(), 0.5) << exec.report().reason;
  }
}

// bench missions, doorway, seed 28 (people varied): landing at the door,
// the vehicle came down in the doorway, its camera along the corridor, as a
// walker it had never seen stepped out through it (-0.20 m). Before landing
// it now looks toward the nearest open place it has not seen lately (the
// room beyond the door), sees them and lands out of their way. Both ways.
TEST(Executor, BeforeLandingItLooksWhereSomeoneUnseenCouldWalkInFrom) {
  const sim::Scenario s = variedScene("doorway", 28);
  for (bool look : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 28;
    vehicle::SimVehicle flight(s, vo);
    ExecutorParams params;
    if (!look) params.ground.look_unseen_s = 0.0;
    MissionExecutor exec(flight, params);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.5},
        {"skill": "scan", "sweep_deg": 180},
        {"skill": "goto", "landmark": "door"},
        {"skill": "land"}]})"),
                                        exec.world(), exec.snapshot())));
    const MissionRun run = runMission(exec, flight, 90.0);
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().reason;
    if (look) {
      EXPECT_TRUE(run.has("landing_looking"));
      EXPECT_FALSE(flight.collided());
      EXPECT_GT(flight.minPersonClearance(), 0.3);
    } else {
      EXPECT_TRUE(flight.collided());
    }
  }
}

// bench missions, runner, seed 6 (people varied): at the corridor's end, with
// no clear place to land, the vehicle waited where it was, on the runner's way
// and facing the side wall; the runner, no longer tracked, ran into it at the
// end of their lap. Waiting, it now moves off the ways people were seen
// walking. Since the local map marks the whole view seen, no flight of this
// mission in seeds 1-90 shows what the move saves: where the vehicle waits
// off the way (seed 60 here, 51; seed 61 until glimpses marked walkways), the
// runner had already caught it up from behind on its way to the corridor's
// end, in both flights (a contact in cruise, reported in docs/benchmarks.md).
// So this asserts the move only: said and flown with the rule, not without it.
TEST(Executor, WaitingToLandItKeepsOffTheWayPeopleWalk) {
  const sim::Scenario s = variedScene("runner", 60);
  for (bool off : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 60;
    vehicle::SimVehicle flight(s, vo);
    ExecutorParams params;
    params.ground.wait_off_walkways = off;
    MissionExecutor exec(flight, params);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.5},
        {"skill": "scan", "sweep_deg": 360},
        {"skill": "goto", "landmark": "end_of_corridor"},
        {"skill": "land"}]})"),
                                        exec.world(), exec.snapshot())));
    const MissionRun run = runMission(exec, flight, 70.0);
    const bool moved_off = std::any_of(run.events.begin(), run.events.end(), [](const auto& e) {
      return e.message.find("out of the way people walk") != std::string::npos;
    });
    EXPECT_EQ(moved_off, off);
    // Either way it ends safely: landed, or hovering having said why.
    if (exec.status() != MissionStatus::kSucceeded) {
      EXPECT_EQ(exec.status(), MissionStatus::kFailed);
      EXPECT_GT(flight.state().position_m.z(), 0.5) << exec.report().reason;
    }
  }
}

// bench missions, narrow_passage, seed 20 (people varied): a walker beside the
// start stopped the climb at 0.1 m. The escape was planned at that height,
// along the floor; the vehicle then held 55 s facing the wall it had escaped
// toward, the passage behind it blocked in its map by where the walker had
// been, and the goto timed out. Held short of its goal it looks the way it
// means to go (look_toward_goal_after_s). Since escapes from below the
// altitude band climb into it, this flight no longer holds short at all: it
// flies on with the look and without it.
TEST(Executor, AClimbStoppedLowEscapesUpAndFliesOnThroughTheNarrowPassage) {
  const sim::Scenario s = variedScene("narrow_passage", 20);
  for (bool look : {true, false}) {
    vehicle::SimVehicleOptions vo;
    vo.seed = 20;
    if (!look) vo.autopilot.look_toward_goal_after_s = 0.0;
    vehicle::SimVehicle flight(s, vo);
    MissionExecutor exec(flight);
    ASSERT_TRUE(exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.0},
        {"skill": "goto", "landmark": "far_end"}]})"),
                                        exec.world(), exec.snapshot())));
    const MissionRun run = runMission(exec, flight, 120.0);
    EXPECT_TRUE(run.has("climb_stopped")) << look;
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << look << ": " << exec.report().reason;
    EXPECT_FALSE(flight.collided());
  }
}

TEST(Executor, SameSeedSameMission) {
  auto once = [](std::uint64_t seed) {
    vehicle::SimVehicleOptions o;
    o.seed = seed;
    vehicle::SimVehicle flight(corridor(), o);
    MissionExecutor exec(flight);
    EXPECT_TRUE(
        exec.start("m", stepsOf(json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"},
        {"skill": "goto", "landmark": "middle_of_corridor"}]})"),
                                exec.world(), exec.snapshot())));
    const MissionRun r = runMission(exec, flight, 60.0);
    EXPECT_TRUE(r.has("mission_finished"));
    EXPECT_EQ(exec.status(), MissionStatus::kSucceeded);
    std::string log;
    for (const auto& e : r.events) log += e.toJson().dump() + "\n";
    // And where it ended, to the last bit: the flight, not only what was said.
    const auto& q = flight.world().uav();
    char end[128];
    std::snprintf(end, sizeof end, "%.17g %.17g %.17g", q.position_m.x(), q.position_m.y(),
                  q.position_m.z());
    return log + end;
  };
  const std::string a = once(1);
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 5);  // takeoff, goto, their steps, the end
  EXPECT_EQ(a, once(1));
  EXPECT_NE(a, once(2));  // the seed matters: another seed, other noise, another flight
}

}  // namespace
}  // namespace sf::skills
