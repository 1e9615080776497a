// The flight-safety monitor: each failsafe raised once when its condition
// starts and cleared once when it ends (unit tests on made-up inputs), the
// battery's energy arithmetic, the configuration's strictness; then each
// failsafe's action carried out by the executor in the simulated world, with
// the fault injected: a camera that stops delivering frames, a drained
// battery, a gust through the ceiling and through the fence, a blocked way.

#include "skills/safety.hpp"
#include "sim/scenario.hpp"
#include "skills/executor.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <gtest/gtest.h>

#include <functional>

namespace sf::skills {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------- monitor

SafetyInputs hovering(double t, const Eigen::Vector3d& p = {5, 0, 1.2}) {
  SafetyInputs in;
  in.t_s = t;
  in.position_m = p;
  in.flying = true;
  in.last_frame_s = t;
  return in;
}

SafetyMonitor monitor(const SafetyParams& p = {}) {
  return SafetyMonitor(p, {0, -2, 0}, {15, 2, 3}, 0.3);
}

std::vector<std::string> kinds(const std::vector<SafetyEvent>& ev, bool raised) {
  std::vector<std::string> out;
  for (const auto& e : ev)
    if (e.raised == raised) out.push_back(to_string(e.kind));
  return out;
}

TEST(SafetyMonitor, NothingIsRaisedInsideTheLimits) {
  SafetyMonitor m = monitor();
  for (double t = 0; t < 30; t += 0.1) EXPECT_TRUE(m.check(hovering(t)).empty()) << t;
}

TEST(SafetyMonitor, TheGeofenceIsBreachedWithinItsMarginAndClearsOnce) {
  SafetyMonitor m = monitor();  // margin 0.1 m
  EXPECT_TRUE(m.check(hovering(0, {5, 1.85, 1})).empty());
  auto ev = m.check(hovering(0.1, {5, 1.95, 1}));
  ASSERT_EQ(kinds(ev, true), std::vector<std::string>{"geofence"});
  EXPECT_EQ(ev[0].action, FailsafeAction::kHold);
  EXPECT_NEAR(ev[0].data["distance_inside_m"].get<double>(), 0.05, 1e-9);
  EXPECT_TRUE(m.check(hovering(0.2, {5, 2.3, 1})).empty());  // raised once, not every frame
  ev = m.check(hovering(0.3, {5, 1.5, 1}));
  EXPECT_EQ(kinds(ev, false), std::vector<std::string>{"geofence"});
  // Every side, and the ceiling.
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(-0.5, 0, 1), Eigen::Vector3d(14.95, 0, 1),
                                   Eigen::Vector3d(5, -1.99, 1), Eigen::Vector3d(5, 0, 2.95)}) {
    SafetyMonitor fresh = monitor();
    const auto e = fresh.check(hovering(0, p));
    EXPECT_FALSE(kinds(e, true).empty()) << p.transpose();
    EXPECT_TRUE(fresh.active(Failsafe::kGeofence)) << p.transpose();
  }
  // Not on the ground.
  SafetyInputs landed = hovering(0, {-1, 0, 0});
  landed.flying = false;
  EXPECT_TRUE(monitor().check(landed).empty());
}

TEST(SafetyMonitor, AltitudeAboveTheLimit) {
  SafetyParams p;
  p.max_altitude_m = 2.0;
  SafetyMonitor m = monitor(p);
  EXPECT_TRUE(m.check(hovering(0, {5, 0, 1.99})).empty());
  EXPECT_EQ(kinds(m.check(hovering(0.1, {5, 0, 2.01})), true),
            std::vector<std::string>{"altitude"});
  EXPECT_EQ(kinds(m.check(hovering(0.2, {5, 0, 1.9})), false),
            std::vector<std::string>{"altitude"});
  // Unset: the fence's top less the validation margin.
  EXPECT_DOUBLE_EQ(monitor().maxAltitude(), 2.7);
}

TEST(SafetyMonitor, APersonNearerThanTheMinimumIsAnEvent) {
  SafetyMonitor m = monitor();  // 0.5 m, report
  SafetyInputs in = hovering(0);
  in.people = {{5.6, 0.0}, {9, 1}};
  EXPECT_TRUE(m.check(in).empty());
  in.people[0] = {5.3, 0.2};
  auto ev = m.check(in);
  ASSERT_EQ(kinds(ev, true), std::vector<std::string>{"clearance"});
  EXPECT_EQ(ev[0].action, FailsafeAction::kReport);
  EXPECT_NEAR(ev[0].data["distance_m"].get<double>(), std::hypot(0.3, 0.2), 1e-9);
  in.people[0] = {5.2, 0.1};  // nearer still: still the same violation
  EXPECT_TRUE(m.check(in).empty());
  in.people[0] = {6.0, 0.0};
  ev = m.check(in);
  ASSERT_EQ(kinds(ev, false), std::vector<std::string>{"clearance"});
  EXPECT_NEAR(ev[0].data["distance_m"].get<double>(), std::hypot(0.2, 0.1), 1e-9);  // the closest
}

TEST(SafetyMonitor, NoFramesForLongerThanTheTimeoutIsADropout) {
  SafetyMonitor m = monitor();  // 0.5 s
  SafetyInputs in = hovering(10.0);
  in.last_frame_s = 9.55;
  EXPECT_TRUE(m.check(in).empty());
  in.t_s = 10.06;
  EXPECT_EQ(kinds(m.check(in), true), std::vector<std::string>{"sensor_dropout"});
  in.t_s = 11.0;
  EXPECT_TRUE(m.check(in).empty());
  in.last_frame_s = 11.0;
  EXPECT_EQ(kinds(m.check(in), false), std::vector<std::string>{"sensor_dropout"});
}

TEST(SafetyMonitor, BrakingForLongerThanThePlannerTimeout) {
  SafetyParams p;
  p.planner_timeout_s = 2.0;
  SafetyMonitor m = monitor(p);
  SafetyInputs in = hovering(0);
  in.planner_braking = true;
  for (double t = 0; t < 1.95; t += 0.1) {
    in.t_s = in.last_frame_s = t;
    EXPECT_TRUE(m.check(in).empty()) << t;
  }
  // A safe trajectory in between starts the count again.
  in.planner_braking = false;
  in.t_s = in.last_frame_s = 2.0;
  EXPECT_TRUE(m.check(in).empty());
  in.planner_braking = true;
  std::vector<std::string> raised;
  double at = -1;
  for (double t = 2.1; t < 6; t += 0.1) {
    in.t_s = in.last_frame_s = t;
    for (const auto& k : kinds(m.check(in), true)) {
      raised.push_back(k);
      at = t;
    }
  }
  EXPECT_EQ(raised, std::vector<std::string>{"planner"});
  EXPECT_NEAR(at, 4.1, 1e-6);
}

TEST(SafetyMonitor, BatteryLowThenCriticalEachOnce) {
  SafetyMonitor m = monitor();  // 30 % return home, 15 % land
  std::vector<std::pair<std::string, FailsafeAction>> seen;
  for (double b = 40; b > 5; b -= 0.5) {
    SafetyInputs in = hovering(0);
    in.battery_percent = b;
    for (const auto& e : m.check(in))
      if (e.raised) seen.emplace_back(to_string(e.kind), e.action);
  }
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], std::make_pair(std::string("battery_low"), FailsafeAction::kReturnHome));
  EXPECT_EQ(seen[1], std::make_pair(std::string("battery_critical"), FailsafeAction::kLand));
}

TEST(SimBattery, EnergyDrawnAndCharged) {
  vehicle::BatteryParams p;  // 60 Wh, 180 W hovering, +6 W per (m/s)^2
  vehicle::SimBattery b(p);
  for (int i = 0; i < 600; ++i) b.update(0.1, true, 0.0);  // a minute hovering: 3 Wh
  EXPECT_NEAR(b.percent(), 95.0, 1e-9);
  for (int i = 0; i < 600; ++i) b.update(0.1, true, 2.0);  // at 2 m/s: 204 W, 3.4 Wh
  EXPECT_NEAR(b.percent(), 95.0 - 100.0 * 3.4 / 60.0, 1e-9);
  EXPECT_NEAR(b.powerW(), 204.0, 1e-9);
  for (int i = 0; i < 150; ++i) b.update(0.1, false, 0.0);  // 15 s on the ground at 20 %/min
  EXPECT_NEAR(b.percent(), 95.0 - 100.0 * 3.4 / 60.0 + 5.0, 1e-9);
  b.setPercent(1.0);
  for (int i = 0; i < 600; ++i) b.update(0.1, true, 0.0);
  EXPECT_EQ(b.percent(), 0.0);  // never below empty
}

TEST(SafetyConfig, ReadsEveryKeyAndRefusesWhatIsWrong) {
  SafetyParams p;
  applySafetyJson(p, json::parse(R"({"sensor_dropout": {"timeout_s": 1.5, "action": "land"},
      "battery_low": {"percent": 40, "action": "hold"}, "battery": {"capacity_wh": 10}})"));
  EXPECT_EQ(p.sensor_timeout_s, 1.5);
  EXPECT_EQ(p.sensor_action, FailsafeAction::kLand);
  EXPECT_EQ(p.battery_low_percent, 40);
  EXPECT_EQ(p.battery_low_action, FailsafeAction::kHold);
  EXPECT_EQ(p.battery.capacity_wh, 10);
  // What it writes, it reads back the same.
  SafetyParams q;
  applySafetyJson(q, safetyJson(p));
  EXPECT_EQ(safetyJson(q), safetyJson(p));

  auto error = [](const char* text) {
    SafetyParams r;
    try {
      applySafetyJson(r, json::parse(text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error(R"({"geofense": {}})").find("/geofense"), std::string::npos);
  EXPECT_NE(error(R"({"geofence": {"action": "explode"}})").find("/geofence/action"),
            std::string::npos);
  EXPECT_NE(error(R"({"planner": {"timeout_s": -1}})").find("/planner/timeout_s"),
            std::string::npos);
  EXPECT_NE(error(R"({"planner": {"margin_m": 1}})").find("/planner/margin_m"), std::string::npos);
  EXPECT_NE(error(R"({"battery": {"capacity_wh": "big"}})").find("/battery/capacity_wh"),
            std::string::npos);
  EXPECT_NE(error(R"({"battery_critical": {"percent": 50}})").find("battery_critical"),
            std::string::npos);
}

// ---------------------------------------------------------------- in flight

sim::Scenario emptyCorridor() {
  sim::Scenario s =
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
  s.people.clear();
  return s;
}

std::vector<Step> stepsOf(const char* script, const vehicle::SimVehicle&,
                          const MissionExecutor& e) {
  const auto r = validateScript(json::parse(script), e.world(), e.snapshot());
  EXPECT_TRUE(r.ok()) << toString(r.problems);
  return r.steps;
}

struct Flown {
  std::vector<MissionEvent> events;
  const MissionEvent* find(const std::string& type, const std::string& failsafe = "") const {
    for (const auto& e : events)
      if (e.type == type && (failsafe.empty() || e.data.value("failsafe", "") == failsafe))
        return &e;
    return nullptr;
  }
  /// Every message, one per line (for a failure's explanation).
  std::string said() const {
    std::string out;
    for (const auto& e : events) out += e.type + ": " + e.message + "\n";
    return out;
  }
};

/// Ticks for `seconds` of simulated time, calling `at` with the time since the start.
Flown fly(MissionExecutor& exec, vehicle::SimVehicle& flight, double seconds,
          const std::function<void(double)>& at = {}) {
  Flown r;
  const double t0 = flight.time();
  while (flight.time() - t0 < seconds) {
    if (at) at(flight.time() - t0);
    auto ev = exec.tick();
    r.events.insert(r.events.end(), ev.begin(), ev.end());
  }
  return r;
}

TEST(Failsafe, NoDepthFramesBrakeAndHoverThenTheMissionResumes) {
  vehicle::SimVehicle f2(emptyCorridor());
  MissionExecutor e2(f2);
  ASSERT_TRUE(e2.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor"}, {"skill": "land"}]})",
                                    f2, e2)));
  double cut_at = -1, raised_at = -1, cleared_at = -1;
  Eigen::Vector3d held{0, 0, 0}, held_estimate{0, 0, 0};
  double max_drift = 0, max_estimate_drift = 0;
  const Flown r = fly(e2, f2, 70.0, [&](double) {
    const auto& q = f2.world().uav();
    if (cut_at < 0 && q.position_m.x() > 4.0) {
      cut_at = f2.time();
      f2.setCameraDropout(true);
    }
    if (cut_at > 0 && f2.time() >= cut_at + 4.0) f2.setCameraDropout(false);
    if (e2.paused()) {
      if (raised_at < 0) raised_at = f2.time();
      if (f2.time() > raised_at + 1.5) {
        // Without frames the estimate is dead reckoning without white noise of
        // note: hold in it, and let the truth wander by the odometry's error.
        const Eigen::Vector3d e = f2.world().odometry().toOdometry(q).position_m;
        if (held.isZero()) {
          held = q.position_m;
          held_estimate = e;
        }
        max_drift = std::max(max_drift, (q.position_m - held).norm());
        max_estimate_drift = std::max(max_estimate_drift, (e - held_estimate).norm());
      }
    } else if (raised_at > 0 && cleared_at < 0) {
      cleared_at = f2.time();
    }
  });
  ASSERT_GT(cut_at, 0);
  const MissionEvent* raised = r.find("failsafe", "sensor_dropout");
  ASSERT_NE(raised, nullptr);
  EXPECT_NE(raised->message.find("braking and hovering until they return"), std::string::npos)
      << raised->message;
  EXPECT_GT(raised->t_s - cut_at, 0.45);  // not before the timeout (0.5 s, one frame's slack)
  EXPECT_LT(raised->t_s - cut_at, 0.6);
  // Braked and held still (in its own estimate) while blind ...
  EXPECT_LT(max_estimate_drift, 0.05);
  // ... while the truth drifted with the dead reckoning: its velocity error walks
  // 0.05 m/s/sqrt(s) per axis, so over the ~3 s held (1 s after the cut) the drift
  // is ~0.1 m per axis at 1 sigma; 4 sigma of both axes is 0.6 m.
  EXPECT_LT(max_drift, 0.6);
  const MissionEvent* cleared = r.find("failsafe_cleared", "sensor_dropout");
  ASSERT_NE(cleared, nullptr);
  EXPECT_NE(cleared->message.find("Resuming"), std::string::npos);
  EXPECT_NEAR(cleared->t_s, cut_at + 4.0, 0.1);
  // Then the mission went on and ended as planned.
  EXPECT_EQ(e2.status(), MissionStatus::kSucceeded) << e2.report().summary;
  EXPECT_TRUE(e2.landed());
  // Landed at the goal in the odometry's frame, which now sits off the world by
  // what the dead reckoning integrated.
  const auto& odo = f2.world().odometry();
  EXPECT_NEAR(odo.toOdometry(f2.world().uav()).position_m.x(), 14.5, 0.4);
  EXPECT_NEAR(f2.world().uav().position_m.x(), 14.5, 0.4 + odo.positionDrift().norm());
  EXPECT_FALSE(f2.collided());
}

TEST(Failsafe, BatteryLowReturnsHomeAndLandsThenRefusesToFly) {
  ExecutorParams params;
  vehicle::SimVehicleOptions vo;
  vo.battery.initial_percent = 30.6;  // about 7 s of flight above 30 %
  vo.battery.charge_percent_per_min = 0.0;
  vehicle::SimVehicle flight(emptyCorridor(), vo);
  MissionExecutor exec(flight, params);
  const Eigen::Vector3d home = flight.world().uav().position_m;
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor"}, {"skill": "hover", "duration_s": 5},
      {"skill": "land"}]})",
                                      flight, exec)));
  double farthest = 0;
  const Flown r = fly(exec, flight, 60.0, [&](double) {
    farthest = std::max(farthest, flight.world().uav().position_m.x());
  });
  const MissionEvent* low = r.find("failsafe", "battery_low");
  ASSERT_NE(low, nullptr);
  EXPECT_NE(low->message.find("returning home"), std::string::npos) << low->message;
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("battery low"), std::string::npos) << exec.report().reason;
  EXPECT_GT(farthest, 3.0);  // it had gone some way
  const MissionEvent* landed = r.find("landed");
  ASSERT_NE(landed, nullptr);
  EXPECT_NE(landed->message.find("Home"), std::string::npos) << landed->message;
  EXPECT_TRUE(exec.landed());
  EXPECT_LT((flight.world().uav().position_m - home).head<2>().norm(), 0.4) << r.said();
  EXPECT_FALSE(flight.collided());
  // Below the threshold nothing takes off; landing-only scripts are allowed.
  EXPECT_NE(exec.whyNotReady().find("battery"), std::string::npos);
  EXPECT_FALSE(exec.start(
      "m2", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"}]})", flight, exec)));
}

TEST(Failsafe, BatteryCriticalLandsWhereItIs) {
  ExecutorParams params;
  vehicle::SimVehicleOptions vo;
  params.safety.battery_low_action = FailsafeAction::kReport;
  params.safety.battery_low_percent = 16.0;
  vo.battery.initial_percent = 15.6;
  vehicle::SimVehicle flight(emptyCorridor(), vo);
  MissionExecutor exec(flight, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor"}]})",
                                      flight, exec)));
  double cut_x = -1;
  const Flown r = fly(exec, flight, 40.0, [&](double) {
    if (cut_x < 0 && exec.safety().active(Failsafe::kBatteryCritical))
      cut_x = flight.world().uav().position_m.x();
  });
  ASSERT_NE(r.find("failsafe", "battery_low"), nullptr);  // reported only
  const MissionEvent* crit = r.find("failsafe", "battery_critical");
  ASSERT_NE(crit, nullptr);
  EXPECT_NE(crit->message.find("landing where I am"), std::string::npos);
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_TRUE(exec.landed());
  ASSERT_GT(cut_x, 1.0);
  EXPECT_LT(flight.world().uav().position_m.x(), 14.0);
  EXPECT_NEAR(flight.world().uav().position_m.x(), cut_x, 1.0);  // braking distance
  EXPECT_LT(flight.world().uav().position_m.z(), 0.1);
}

// Battery critical lands where it is only when no person is near: over the
// walker's way in the corridor, it comes down beside it.
TEST(Failsafe, BatteryCriticalLandsBesideTheWayAWalkerWalks) {
  ExecutorParams params;
  vehicle::SimVehicleOptions vo;
  params.safety.battery_low_action = FailsafeAction::kReport;
  params.safety.battery_low_percent = 16.0;
  vo.battery.initial_percent = 16.6;
  vo.battery.charge_percent_per_min = 0.0;
  const sim::Scenario corridor =
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
  vehicle::SimVehicle flight(corridor, vo);
  MissionExecutor exec(flight, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "x_m": 5.0, "y_m": 0.0}, {"skill": "hover", "duration_s": 60}]})",
                                      flight, exec)));
  const Flown r = fly(exec, flight, 90.0);
  const MissionEvent* crit = r.find("failsafe", "battery_critical");
  ASSERT_NE(crit, nullptr) << r.said();
  EXPECT_TRUE(exec.landed()) << r.said();
  EXPECT_FALSE(flight.collided()) << r.said();
  // Beside the way: a walker passing on their line (y = 0) would keep the
  // missions' clearance goal, 0.3 m surface to surface, from the vehicle.
  const Eigen::Vector3d p = flight.world().uav().position_m;
  const double beside =
      0.5 * flight.world().personPath(0).at(0.0).body.width_m + corridor.vehicle.radius_m + 0.3;
  EXPECT_GE(std::abs(p.y()), beside) << p.transpose() << "\n" << r.said();
}

TEST(Failsafe, AGustThroughTheCeilingStopsTheMissionAndHoldsBelowTheLimit) {
  vehicle::SimVehicle flight(emptyCorridor());
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "hover", "duration_s": 30}]})",
                                      flight, exec)));
  // Wind lifting the vehicle at 2 m/s for 1 s, stronger than its controller.
  const Flown r = fly(exec, flight, 25.0, [&](double t) {
    if (t > 6.0 && t < 7.0) flight.gust({0, 0, 2.0});
  });
  const MissionEvent* alt = r.find("failsafe", "altitude");
  ASSERT_NE(alt, nullptr);
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("altitude"), std::string::npos) << exec.report().reason;
  const auto& q = flight.world().uav();
  EXPECT_LT(q.position_m.z(), exec.safety().maxAltitude());
  EXPECT_GT(q.position_m.z(), 1.0);
  EXPECT_LT(q.velocity_mps.norm(), 0.05);
  EXPECT_NE(r.find("failsafe_cleared", "altitude"), nullptr);
  EXPECT_FALSE(flight.collided());
}

TEST(Failsafe, AGustThroughTheFenceHoldsInside) {
  sim::Scenario s = emptyCorridor();
  s.statics.clear();  // open ground: only the geofence stops the vehicle
  vehicle::SimVehicle flight(s);
  MissionExecutor exec(flight);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "x_m": 5, "y_m": 1.5}, {"skill": "hover", "duration_s": 30}]})",
                                      flight, exec)));
  // Wind pushing north at 1.5 m/s for 0.6 s once it hovers at y = 1.5.
  double gust_from = -1, max_y = 0;
  bool gusted = false;
  const Flown r = fly(exec, flight, 40.0, [&](double) {
    if (gust_from < 0 && exec.running() && exec.currentStep() == 2) gust_from = flight.time();
    if (gust_from > 0 && flight.time() < gust_from + 0.6) {
      flight.gust({0, 1.5, 0});
      gusted = true;
    }
    max_y = std::max(max_y, flight.world().uav().position_m.y());
  });
  ASSERT_TRUE(gusted);
  const MissionEvent* fence = r.find("failsafe", "geofence");
  ASSERT_NE(fence, nullptr);
  EXPECT_NE(fence->message.find("inside the limits"), std::string::npos) << fence->message;
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  const auto& q = flight.world().uav();
  EXPECT_GT(max_y, 1.9);  // the gust did cross the margin
  // Held back inside, in its own frame (the odometry's, whose drift the truth carries).
  EXPECT_LE(flight.world().odometry().toOdometry(q).position_m.y(), 2.0 - 0.1 - 0.2 + 0.02);
  EXPECT_LT(q.velocity_mps.norm(), 0.05);
  EXPECT_NE(r.find("failsafe_cleared", "geofence"), nullptr);
}

TEST(Failsafe, ABlockedWayFailsTheStepAfterThePlannerTimeout) {
  sim::Scenario s = emptyCorridor();
  s.statics.push_back(
      {"blocking_wall", sim::ObjectClass::kWall, {{7.0, -2.0, 0.0}, {7.3, 2.0, 3.0}}});
  vehicle::SimVehicle flight(s);
  ExecutorParams params;
  params.safety.planner_timeout_s = 3.0;
  MissionExecutor exec(flight, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor"}]})",
                                      flight, exec)));
  // Until the step fails (at most a minute), then two seconds more: still braked.
  Flown r;
  for (double t0 = flight.time(); exec.running() && flight.time() - t0 < 60.0;) {
    auto ev = exec.tick();
    r.events.insert(r.events.end(), ev.begin(), ev.end());
  }
  const Flown after = fly(exec, flight, 2.0);
  r.events.insert(r.events.end(), after.events.begin(), after.events.end());
  const MissionEvent* planner = r.find("failsafe", "planner");
  ASSERT_NE(planner, nullptr);
  EXPECT_NE(planner->message.find("No safe trajectory for 3.0 s"), std::string::npos)
      << planner->message;
  EXPECT_EQ(exec.status(), MissionStatus::kFailed);
  EXPECT_NE(exec.report().reason.find("goto"), std::string::npos);
  EXPECT_FALSE(flight.collided());
  EXPECT_LT(flight.world().uav().velocity_mps.norm(), 0.05);
}

TEST(Failsafe, AnEmergencyStopEndsTheFlightHome) {
  ExecutorParams params;
  vehicle::SimVehicleOptions vo;
  vo.battery.initial_percent = 30.4;
  vehicle::SimVehicle flight(emptyCorridor(), vo);
  MissionExecutor exec(flight, params);
  ASSERT_TRUE(exec.start("m", stepsOf(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "goto", "landmark": "end_of_corridor"}]})",
                                      flight, exec)));
  bool stopped = false;
  fly(exec, flight, 20.0, [&](double) {
    if (!stopped && exec.maneuver() == "return_home" &&
        flight.world().uav().velocity_mps.norm() > 0.5) {
      exec.emergencyStop();
      stopped = true;
    }
  });
  ASSERT_TRUE(stopped);
  EXPECT_EQ(exec.maneuver(), "");
  EXPECT_FALSE(exec.landed());  // hold is the default e-stop action
  EXPECT_LT(flight.world().uav().velocity_mps.norm(), 0.05);
}

}  // namespace
}  // namespace sf::skills
