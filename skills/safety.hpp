#pragma once
// The flight-safety monitor below the executor, after PX4's and ArduPilot's
// failsafes: each condition has a threshold and a configured action, and the
// monitor raises it once when the condition starts and clears it once when it
// ends. It only judges; the executor carries the action out, whatever mission
// (or language model) asked for the flight.
//
//   geofence          closer than margin to the fence, or beyond  -> hold (default)
//   altitude          above the maximum altitude                  -> hold
//   clearance         a tracked person nearer than the minimum    -> report (an event)
//   sensor_dropout    no depth frame for longer than the timeout  -> hold, resume on return
//   planner           no safe trajectory for longer than allowed  -> hold and report
//   battery_low       charge below the low threshold              -> return home
//   battery_critical  charge below the critical threshold         -> land where it is
//
// The battery's charge is the vehicle's (vehicle/vehicle.hpp); the simulated
// pack's parameters are configured in this section too.

#include "vehicle/sim_battery.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sf::skills {

/// What the executor does when a failsafe is raised, in rising severity.
enum class FailsafeAction { kReport, kHold, kReturnHome, kLand };
const char* to_string(FailsafeAction a);
std::optional<FailsafeAction> failsafeActionFrom(std::string_view s);

enum class Failsafe {
  kGeofence,
  kAltitude,
  kClearance,
  kSensorDropout,
  kPlanner,
  kBatteryLow,
  kBatteryCritical,
};
constexpr int kFailsafeCount = 7;
const char* to_string(Failsafe f);

struct SafetyParams {
  double geofence_margin_m = 0.1;  ///< nearer the fence than this is a breach
  FailsafeAction geofence_action = FailsafeAction::kHold;
  double max_altitude_m = 0.0;  ///< 0: the geofence's top less its margin
  FailsafeAction altitude_action = FailsafeAction::kHold;
  double min_person_clearance_m = 0.5;  ///< horizontal, vehicle centre to a tracked person
  FailsafeAction clearance_action = FailsafeAction::kReport;
  double sensor_timeout_s = 0.5;  ///< no depth frame for this long
  FailsafeAction sensor_action = FailsafeAction::kHold;
  double planner_timeout_s = 10.0;  ///< braking with no safe trajectory this long
  FailsafeAction planner_action = FailsafeAction::kHold;
  double battery_low_percent = 30.0;
  FailsafeAction battery_low_action = FailsafeAction::kReturnHome;
  double battery_critical_percent = 15.0;
  FailsafeAction battery_critical_action = FailsafeAction::kLand;
  vehicle::BatteryParams battery;  ///< the simulated pack (SimVehicle)
};

/// The configuration's failsafe section (docs/safety.md), strictly read:
/// unknown keys, wrong types and values out of range throw
/// std::invalid_argument naming the key.
void applySafetyJson(SafetyParams& p, const nlohmann::json& j);
nlohmann::json safetyJson(const SafetyParams& p);

/// What the monitor reads each frame: the vehicle's own estimate, never the
/// simulator's ground truth.
struct SafetyInputs {
  double t_s = 0.0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  bool flying = false;
  double last_frame_s = 0.0;            ///< time of the last depth frame received
  bool planner_braking = false;         ///< flying to a goal with no safe trajectory
  std::vector<Eigen::Vector2d> people;  ///< confirmed person tracks, now
  double battery_percent = 100.0;
};

struct SafetyEvent {
  Failsafe kind;
  bool raised = true;  ///< false: the condition is over
  FailsafeAction action = FailsafeAction::kReport;
  std::string message;  ///< said aloud
  nlohmann::json data = nlohmann::json::object();
};

class SafetyMonitor {
 public:
  /// `geofence` is the flight area; its top less `default_top_margin_m` is the
  /// maximum altitude unless the params name one.
  SafetyMonitor(const SafetyParams& params, const Eigen::Vector3d& fence_min,
                const Eigen::Vector3d& fence_max, double default_top_margin_m = 0.3);

  /// The failsafes raised and cleared by this frame.
  std::vector<SafetyEvent> check(const SafetyInputs& in);
  bool active(Failsafe f) const { return active_[static_cast<int>(f)]; }
  FailsafeAction actionFor(Failsafe f) const;
  const SafetyParams& params() const { return p_; }
  double maxAltitude() const { return max_alt_; }
  /// `p` moved inside the fence's margin and below the maximum altitude, by
  /// `extra_m` more: where to hold after a breach.
  Eigen::Vector3d clampInside(const Eigen::Vector3d& p, double extra_m = 0.2) const;
  /// Whether the fence or altitude failsafe holds at `p` (so a hold there is
  /// pulled back inside).
  bool outside(const Eigen::Vector3d& p) const;

 private:
  void set(std::vector<SafetyEvent>& out, Failsafe f, bool on, const std::string& raise_text,
           const std::string& clear_text, nlohmann::json data);

  SafetyParams p_;
  Eigen::Vector3d min_, max_;
  double max_alt_;
  std::array<bool, kFailsafeCount> active_{};
  double braking_since_s_ = -1.0;
  double min_clearance_seen_m_ = 1e9;
};

}  // namespace sf::skills
