#pragma once
// Whole missions as the server runs them: a skill script through the mission
// executor over a SimVehicle, ticked in lockstep, with the simulator's ground
// truth kept beside it: clearance to people by phase of flight (take-off,
// cruise, in place, landing), collisions and the phase they happened in, and
// how many people the camera had in view against what count and detect said.
// The generator draws varied missions from a seed (`safeflight bench missions`).

#include "sim/scenario.hpp"
#include "skills/executor.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sf::bench {

/// The phases of flight the outcome is broken down by (MissionExecutor::activity()).
inline constexpr const char* kMissionPhases[] = {"takeoff", "cruise", "in_place", "landing"};

struct CountCheck {
  std::string skill;  ///< count or detect
  int said = 0;       ///< what it reported
  /// People in the camera's view (150+ pixels of the instance mask) over the
  /// window it counted, and of those the ones measured (150+ of those pixels
  /// with a depth) in a frame.
  int in_view = 0;
  int in_range = 0;
  /// Of those in range, the ones measured for kSustainedS or more (in so many
  /// frames): a glimpse shorter than the time a tracker needs to confirm a
  /// walker may go uncounted, one that long may not.
  int in_range_sustained = 0;
  int in_scene = 0;  ///< people in the scene
  static constexpr double kSustainedS = 0.5;
  /// Right: no fewer than the people measured for long, no more than all measured.
  bool right() const { return said >= in_range_sustained && said <= in_range; }
  /// Every person in view over the window: the frames they were in view, of
  /// those within the depth range, and the nearest they came (what a count
  /// that is wrong can be read against).
  struct Person {
    int index = 0;
    int frames = 0, frames_in_range = 0;
    double nearest_m = 1e9;
  };
  std::vector<Person> people;
  nlohmann::json objects = nlohmann::json::array();  ///< what it said it saw
};

struct MissionOutcome {
  skills::MissionStatus status = skills::MissionStatus::kIdle;
  std::string reason;         ///< why it failed (the report's reason)
  std::string failure_cause;  ///< a short class of the reason (failureCause()); empty on success
  bool collision = false;     ///< any contact while the mission ran
  bool collision_static = false;
  std::string collision_phase;  ///< the phase at the first contact
  /// The least surface-to-surface distance to a person in each phase flown.
  std::map<std::string, double> min_clearance_m;
  std::vector<CountCheck> counts;
  double duration_s = 0.0;  ///< simulated, from start to the mission's end
  bool timed_out = false;   ///< still running at the run's limit (then cancelled)
  bool success() const { return status == skills::MissionStatus::kSucceeded && !collision; }
  nlohmann::json toJson() const;
};

struct MissionRunOptions {
  std::uint64_t seed = 1;
  vehicle::SimDetectorKind detector = vehicle::SimDetectorKind::kSim;
  skills::ExecutorParams executor;
  /// The autopilot turns its camera round while in place (AutopilotParams::look_around).
  bool look_around = false;
  /// The way ahead counts as seen free only where no unseen person could have
  /// walked since (AutopilotParams::look_ahead_reach).
  bool look_ahead_reach = false;
  /// In place of AutopilotParams::dynamic_margin_m when >= 0 (for tuning).
  double dynamic_margin_m = -1.0;
  /// AutopilotParams::use_reflex (for comparing the layer's worth).
  bool use_reflex = true;
  /// AutopilotParams::look_speed_cap (to compare).
  bool look_speed_cap = false;
  /// AutopilotParams::turn_back (off): people lost from view who may have
  /// turned back, planned around and looked for (to compare, either or both).
  bool turn_back_plan = false;
  bool turn_back_look = false;
};

/// Flies `script` (validated against the vehicle at the start) in `scene`
/// from landed at its start. A script that does not validate is an error
/// (std::invalid_argument with the problems).
MissionOutcome runMission(const sim::Scenario& scene, const nlohmann::json& script,
                          const MissionRunOptions& options);

/// A short class of a failed mission's reason: takeoff_blocked, no_landing_place,
/// landing_aborted, planner, timeout, geofence, battery, other.
std::string failureCause(const std::string& reason);

/// A varied mission for `scene` drawn from `seed`: a take-off (1.0 to 1.5 m),
/// one to three steps among goto a landmark, a relative move, a scan (with a
/// count after it, half the time), a hover, a turn and a detect, then a land
/// or a return home. It validates against the vehicle landed at the start.
nlohmann::json randomMission(const sim::Scenario& scene, std::uint64_t seed);

}  // namespace sf::bench
