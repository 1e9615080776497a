// The executor's sequencing and failsafes over FakeVehicle, with no simulator
// linked: what it commands (arm, goals, holds, disarm) and in which order, the
// events it says, and what it does when the vehicle reports a fault. The same
// behaviours are flown in the simulated world by executor_test and safety_test.

#include "../vehicle/fake_vehicle.hpp"
#include "skills/executor.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

namespace sf::skills {
namespace {

using nlohmann::json;
using vehicle::FakeVehicle;

vehicle::Site site() {
  vehicle::Site s;
  s.geofence = {Eigen::Vector3d(-1, -3, 0), Eigen::Vector3d(20, 3, 3)};
  s.max_speed_mps = 1.5;
  s.landmarks = {{"door", Eigen::Vector3d(8, 0, 1.2), "the door at the far end"}};
  return s;
}

std::vector<Step> stepsOf(const char* script, const MissionExecutor& e) {
  const auto r = validateScript(json::parse(script), e.world(), e.snapshot());
  EXPECT_TRUE(r.ok()) << toString(r.problems);
  return r.steps;
}

struct Flown {
  std::vector<MissionEvent> events;
  std::vector<std::string> types() const {
    std::vector<std::string> t;
    for (const auto& e : events) t.push_back(e.type);
    return t;
  }
  const MissionEvent* find(const std::string& type, const std::string& failsafe = "") const {
    for (const auto& e : events)
      if (e.type == type && (failsafe.empty() || e.data.value("failsafe", "") == failsafe))
        return &e;
    return nullptr;
  }
};

/// Ticks until the mission ends (or `seconds` of vehicle time); `at` is called
/// each tick with the time since the start, and then the whole span is flown.
Flown fly(MissionExecutor& exec, FakeVehicle& v, double seconds,
          const std::function<void(double)>& at = {}) {
  Flown r;
  auto taken = exec.takeEvents();
  r.events.insert(r.events.end(), taken.begin(), taken.end());
  const double t0 = v.time();
  while (v.time() - t0 < seconds) {
    if (at) at(v.time() - t0);
    auto ev = exec.tick();
    r.events.insert(r.events.end(), ev.begin(), ev.end());
    if (!at && !exec.running() && exec.maneuver().empty()) break;
  }
  return r;
}

TEST(ExecutorSequencing, TakeOffFlyLandArmsCommandsInOrderAndDisarms) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  EXPECT_TRUE(exec.landed());
  EXPECT_FALSE(v.armed());
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "goto", "landmark": "door"},
      {"skill": "land"}]})",
                                        exec)));
  const Flown r = fly(exec, v, 120.0);
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().summary;
  EXPECT_TRUE(exec.landed());
  EXPECT_FALSE(v.armed());
  EXPECT_NEAR(v.state().position_m.x(), 8.0, 1e-6);
  EXPECT_NEAR(v.state().position_m.z(), 0.0, 1e-6);
  // Armed for the climb, one goal for the goto, disarmed on the floor.
  const auto& c = v.commands();
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c.front(), "arm");
  EXPECT_EQ(c.back(), "disarm");
  EXPECT_EQ(std::count(c.begin(), c.end(), "goal"), 1);
  const auto goal = std::find(c.begin(), c.end(), "goal");
  EXPECT_LT(std::find(c.begin(), c.end(), "arm"), goal);
  // The events say it in order: three steps started and done, then the end.
  std::vector<std::string> steps;
  for (const auto& e : r.events)
    if (e.type == "step_started" || e.type == "step_finished")
      steps.push_back(e.type + ":" + e.skill);
  EXPECT_EQ(steps, (std::vector<std::string>{"step_started:takeoff", "step_finished:takeoff",
                                             "step_started:goto", "step_finished:goto",
                                             "step_started:land", "step_finished:land"}));
  EXPECT_EQ(r.types().front(), "mission_started");
  EXPECT_EQ(r.types().back(), "mission_finished");
  // Up to 1 m, across to the door (1.2 m high), down from there.
  EXPECT_NEAR(exec.report().distance_m, 1.0 + std::hypot(8.0, 0.2) + 1.2, 0.01);
}

TEST(ExecutorSequencing, AMotionStepWhileLandedFailsAndNothingMoves) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  // Validation refuses it; steps validated for a flying vehicle are refused
  // again by the executor, which checks the vehicle as it is.
  EXPECT_FALSE(validateScript(json::parse(R"({"version": 1, "steps": [
      {"skill": "goto", "landmark": "door"}]})"),
                              exec.world(), exec.snapshot())
                   .ok());
  VehicleSnapshot flying = exec.snapshot();
  flying.flying = true;
  flying.position_m.z() = 1.0;
  const auto r = validateScript(json::parse(R"({"version": 1, "steps": [
      {"skill": "goto", "landmark": "door"}]})"),
                                exec.world(), flying);
  ASSERT_TRUE(r.ok()) << toString(r.problems);
  ASSERT_TRUE(exec.start("m-1", r.steps));
  fly(exec, v, 10.0);
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("take off first"), std::string::npos) << exec.report().reason;
  EXPECT_FALSE(v.armed());
  EXPECT_LT(v.distanceFlown(), 1e-9);
}

TEST(ExecutorSequencing, ABlockedWayFailsTheStepAfterThePlannerTimeoutAndHolds) {
  FakeVehicle v(site(), {0, 0, 0});
  ExecutorParams p;
  p.safety.planner_timeout_s = 2.0;
  MissionExecutor exec(v, p);
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "goto", "landmark": "door"},
      {"skill": "land"}]})",
                                        exec)));
  double blocked_at = -1, x_blocked = 0;
  const Flown r = fly(exec, v, 30.0, [&](double) {
    if (blocked_at < 0 && v.state().position_m.x() > 3.0) {
      blocked_at = v.time();
      x_blocked = v.state().position_m.x();
      v.setBlocked(true);
    }
  });
  ASSERT_GT(blocked_at, 0);
  const MissionEvent* raised = r.find("failsafe", "planner");
  ASSERT_NE(raised, nullptr);
  EXPECT_GE(raised->t_s - blocked_at, 2.0 - 1e-9);  // not before the timeout
  EXPECT_LT(raised->t_s - blocked_at, 2.0 + 0.2);   // and soon after it
  EXPECT_EQ(exec.status(), MissionStatus::kFailed) << exec.report().summary;
  EXPECT_FALSE(exec.landed());  // hold: hovering where it stopped
  EXPECT_EQ(v.commands().back(), "hold");
  EXPECT_NEAR(v.state().position_m.x(), x_blocked, 0.1);
  EXPECT_TRUE(v.armed());
}

TEST(ExecutorSequencing, NoFramesPauseTheMissionUntilTheyReturn) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "goto", "landmark": "door"},
      {"skill": "land"}]})",
                                        exec)));
  double cut_at = -1, x_cut = 0, x_max_paused = 0;
  const Flown r = fly(exec, v, 60.0, [&](double) {
    if (cut_at < 0 && v.state().position_m.x() > 2.0) {
      cut_at = v.time();
      v.setCameraDropout(true);
    }
    if (cut_at > 0 && exec.paused()) {
      if (x_cut == 0) x_cut = v.state().position_m.x();
      x_max_paused = std::max(x_max_paused, v.state().position_m.x());
    }
    if (cut_at > 0 && v.time() >= cut_at + 3.0) v.setCameraDropout(false);
  });
  const MissionEvent* raised = r.find("failsafe", "sensor_dropout");
  const MissionEvent* cleared = r.find("failsafe_cleared", "sensor_dropout");
  ASSERT_NE(raised, nullptr);
  ASSERT_NE(cleared, nullptr);
  EXPECT_NEAR(raised->t_s - cut_at, 0.5, 0.1);
  EXPECT_NEAR(cleared->t_s - cut_at, 3.0, 0.1);
  EXPECT_LT(x_max_paused - x_cut, 1e-6);  // held still while blind
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().summary;
  EXPECT_NEAR(v.state().position_m.x(), 8.0, 1e-6);
}

TEST(ExecutorSequencing, LowBatteryFliesHomeLandsAndRefusesTheNextMission) {
  FakeVehicle v(site(), {0, 0, 0});
  v.setBatteryPercent(34.0);
  v.setDrain(1.0);  // % per second while armed: low (30 %) after 4 s
  MissionExecutor exec(v);
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "goto", "landmark": "door"},
      {"skill": "land"}]})",
                                        exec)));
  double farthest = 0;
  const Flown r =
      fly(exec, v, 40.0, [&](double) { farthest = std::max(farthest, v.state().position_m.x()); });
  ASSERT_NE(r.find("failsafe", "battery_low"), nullptr);
  EXPECT_NE(exec.status(), MissionStatus::kSucceeded);
  EXPECT_LT(farthest, 8.0);  // turned back before the door
  EXPECT_TRUE(exec.landed());
  EXPECT_LT(v.state().position_m.head<2>().norm(), 1e-6);  // at home
  EXPECT_FALSE(v.armed());
  EXPECT_FALSE(
      exec.start("m-2", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"}]})", exec)));
  EXPECT_NE(exec.whyNotReady().find("battery"), std::string::npos) << exec.whyNotReady();
}

TEST(ExecutorSequencing, EmergencyStopHoldsAtOnceOrLandsAsConfigured) {
  for (const EstopAction action : {EstopAction::kHold, EstopAction::kLand}) {
    FakeVehicle v(site(), {0, 0, 0});
    ExecutorParams p;
    p.estop_action = action;
    MissionExecutor exec(v, p);
    ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
        {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "goto", "landmark": "door"}]})",
                                          exec)));
    bool stopped = false;
    double x_stop = 0, z_stop = 0;
    fly(exec, v, 30.0, [&](double) {
      if (!stopped && v.state().position_m.x() > 4.0) {
        exec.emergencyStop();
        stopped = true;
        x_stop = v.state().position_m.x();
        z_stop = v.state().position_m.z();
      }
    });
    ASSERT_TRUE(stopped);
    EXPECT_EQ(exec.status(), MissionStatus::kStopped);
    EXPECT_NEAR(v.state().position_m.x(), x_stop, 0.1);  // went no farther
    if (action == EstopAction::kHold) {
      EXPECT_FALSE(exec.landed());
      EXPECT_NEAR(v.state().position_m.z(), z_stop, 1e-6);
    } else {
      EXPECT_TRUE(exec.landed());
      EXPECT_NEAR(v.state().position_m.z(), 0.0, 1e-6);
      EXPECT_FALSE(v.armed());
    }
  }
}

TEST(ExecutorSequencing, AFaultTheVehicleReportsIsSaidOnceWhenItComesAndWhenItGoes) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  Flown r;
  auto run = [&](int ticks) {
    for (int i = 0; i < ticks; ++i) {
      auto ev = exec.tick();
      r.events.insert(r.events.end(), ev.begin(), ev.end());
    }
  };
  run(5);
  EXPECT_EQ(r.find("vehicle_fault"), nullptr);
  v.setFaults({{"link_degraded", "The radio link is degraded."}});
  run(20);
  v.setFaults({});
  run(5);
  const auto types = r.types();
  EXPECT_EQ(std::count(types.begin(), types.end(), "vehicle_fault"), 1);
  EXPECT_EQ(std::count(types.begin(), types.end(), "vehicle_fault_cleared"), 1);
  const MissionEvent* raised = r.find("vehicle_fault");
  ASSERT_NE(raised, nullptr);
  EXPECT_EQ(raised->message, "The radio link is degraded.");
  EXPECT_EQ(raised->data.value("fault", ""), "link_degraded");
  EXPECT_LT(raised->t_s, r.find("vehicle_fault_cleared")->t_s);
}

TEST(ExecutorSequencing, APersonTheVehicleReportsIsSaidAndCounted) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  perception::Track person;
  person.id = 7;
  person.status = perception::TrackStatus::kConfirmed;
  person.class_id = perception::kClassPerson;
  person.kf = perception::ConstantVelocityKF(perception::KalmanParams{}, Eigen::Vector2d(5.0, 1.0));
  v.setTracks({person});
  v.pushEvent({autopilot::EventType::kPersonDetected, 0.05, 7, Eigen::Vector3d(5, 1, 0), 0.0});
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "count", "as": "people"},
      {"skill": "land"}]})",
                                        exec)));
  const Flown r = fly(exec, v, 20.0);
  const MissionEvent* seen = r.find("person_detected");
  ASSERT_NE(seen, nullptr);
  EXPECT_FALSE(seen->message.empty());
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().summary;
  EXPECT_EQ(exec.report().results.value("people", json()).value("count", -1), 1)
      << exec.report().results.dump();
}

// Before landing the camera turns toward the nearest person, glimpses
// included: a walker whose track stayed tentative (behind, walking away, never
// confirmed) is looked for.
TEST(ExecutorSequencing, BeforeLandingItLooksForAGlimpsedWalker) {
  FakeVehicle v(site(), {0, 0, 0});
  MissionExecutor exec(v);
  auto person = [](int id, Eigen::Vector2d p, Eigen::Vector2d vel, perception::TrackStatus st,
                   perception::MotionState m, double t) {
    perception::Track tr;
    tr.id = id;
    tr.status = st;
    tr.motion = m;
    tr.hits = 4;
    tr.class_id = perception::kClassPerson;
    tr.kf = perception::ConstantVelocityKF::withState(
        perception::ConstantVelocityKF(perception::KalmanParams{}, p),
        (Eigen::Vector4d() << p, vel).finished());
    tr.last_update_s = t;
    return tr;
  };
  ASSERT_TRUE(exec.start("m-1", stepsOf(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.0}, {"skill": "hover", "duration_s": 1.0},
      {"skill": "land"}]})",
                                        exec)));
  const Flown r = fly(exec, v, 30.0, [&](double) {
    const double t = v.time();
    if (t > 0.5) {
      v.setTracks({});
      return;
    }
    // Seen for half a second: one walking away behind, -x at 1.2 m/s, never
    // confirmed.
    v.setTracks({person(2, Eigen::Vector2d(-1.5 - 1.2 * t, 0.5), {-1.2, 0},
                        perception::TrackStatus::kTentative, perception::MotionState::kMoving, t)});
  });
  const MissionEvent* look = r.find("landing_looking");
  ASSERT_NE(look, nullptr) << "no look before landing";
  EXPECT_FALSE(look->data.value("unseen", true)) << look->message;
  EXPECT_LT(look->data["x_m"].get<double>(), -1.5) << "toward the glimpsed walker";
  EXPECT_EQ(exec.status(), MissionStatus::kSucceeded) << exec.report().summary;
}

}  // namespace
}  // namespace sf::skills
