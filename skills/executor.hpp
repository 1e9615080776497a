#pragma once
// The mission executor: runs a validated script's steps one after another over
// a Vehicle (vehicle/vehicle.hpp; simulated or not, it cannot tell), one
// camera frame per tick (lockstep in tests and `safeflight
// run`; the server ticks it paced to the wall clock). It decides what the
// vehicle does, whatever asked for it: a step that cannot be done fails with a
// reason and the vehicle brakes and hovers; cancel and emergency stop work at
// any moment; the vehicle is never left moving without a plan.

#include "skills/feedback.hpp"
#include "skills/ground_guard.hpp"
#include "skills/safety.hpp"
#include "skills/scene_memory.hpp"
#include "skills/script.hpp"
#include "skills/skill_library.hpp"
#include "vehicle/vehicle.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace sf::skills {

/// kInterrupted: the server stopped while it ran (set when a restarted server
/// finds it still running in its store).
enum class MissionStatus {
  kIdle,
  kRunning,
  kSucceeded,
  kFailed,
  kCancelled,
  kStopped,
  kInterrupted
};
const char* to_string(MissionStatus s);
MissionStatus missionStatusFrom(const std::string& s);

/// One thing that happened, said in words and described for machines.
struct MissionEvent {
  std::string type;  ///< see docs/skills.md: mission_started, step_started, ...
  double t_s = 0.0;
  std::string mission_id;
  int step = -1;  ///< index into the expanded steps, -1 when not about a step
  std::string skill;
  std::string message;  ///< natural language; may be empty for purely machine events
  nlohmann::json data = nlohmann::json::object();
  nlohmann::json toJson() const;
};

enum class EstopAction { kHold, kLand };

struct ExecutorParams {
  EstopAction estop_action = EstopAction::kHold;  ///< after an emergency stop: hover, or land
  double climb_speed_mps = 0.5;                   ///< take-off and landing
  double yaw_rate_radps = 0.8;                    ///< turn and scan
  double step_timeout_factor = 3.0;  ///< a step fails after factor × expected + extra seconds
  double step_timeout_extra_s = 20.0;
  /// The failsafes (planner.timeout_s: braking with no safe trajectory this
  /// long fails the step).
  SafetyParams safety;
  /// Take-off and landing among people (skills/ground_guard.hpp).
  GroundParams ground;
};

struct MissionReport {
  std::string id;
  MissionStatus status = MissionStatus::kIdle;
  std::string reason;  ///< why it failed, was cancelled or stopped
  int steps_done = 0, steps_total = 0;
  double started_s = 0.0, ended_s = 0.0;
  nlohmann::json results = nlohmann::json::object();  ///< named detect/count results
  std::vector<std::string> reports;                   ///< texts of report steps, filled in
  double distance_m = 0.0;
  std::string summary;  ///< one paragraph for the user
  nlohmann::json toJson() const;
  /// Reads what toJson() wrote (missing keys keep their defaults).
  static MissionReport fromJson(const nlohmann::json& j);
};

class MissionExecutor {
 public:
  explicit MissionExecutor(vehicle::Vehicle& vehicle, const ExecutorParams& params = {});

  /// Starts a validated mission. Returns false (and changes nothing) while
  /// another is running, while a failsafe flies the vehicle (landing, going
  /// home) or forbids flying (battery low); whyNotReady() says which.
  bool start(const std::string& id, const std::vector<Step>& steps);
  /// Empty when a mission may start, else why not (in words).
  std::string whyNotReady() const;
  /// Advances the world one frame and the mission; returns what happened.
  std::vector<MissionEvent> tick();
  /// The events emitted since the last tick() by start(), cancel() or
  /// emergencyStop(), to publish them at once (the next tick() would too).
  std::vector<MissionEvent> takeEvents();
  /// Stops the mission: brake and hover. No effect when none runs.
  void cancel(const std::string& why = "cancelled by the user");
  /// Always accepted: stops any mission, brakes, then hovers or lands (params).
  void emergencyStop();

  bool running() const { return report_.status == MissionStatus::kRunning; }
  MissionStatus status() const { return report_.status; }
  int currentStep() const { return step_; }
  const std::vector<Step>& steps() const { return steps_; }
  const MissionReport& report() const { return report_; }
  bool landed() const { return landed_; }
  /// The vehicle now, for validating the next script.
  VehicleSnapshot snapshot() const;
  const SceneMemory& memory() const { return memory_; }
  const vehicle::Vehicle& vehicle() const { return vehicle_; }
  /// What validation knows of the vehicle's site (geofence, landmarks, limits).
  const WorldInfo& world() const { return world_; }
  const SafetyMonitor& safety() const { return monitor_; }
  void setHome(const Eigen::Vector3d& home) { home_ = home; }
  /// The failsafe manoeuvre under way: "", "return_home" or "land".
  std::string maneuver() const;
  /// The active failsafes, with their actions.
  nlohmann::json failsafesJson() const;
  /// Paused by a failsafe (sensor dropout): holding until it clears.
  bool paused() const { return paused_; }
  /// The phase of flight now: "ground", "takeoff" (waiting, climbing, or out
  /// of a person's way during the climb), "cruise" (flying to a target or
  /// home), "in_place" (hovering, turning, scanning, between steps) or
  /// "landing" (choosing the point, going to it, descending, aborted).
  const char* activity() const;

 private:
  /// kTakeoffWait: on the ground until the way up is clear; kGuard: a climb
  /// stopped for a person, the autopilot holding out of their way; kLand: the
  /// landing (its stage in landing_).
  enum class Phase { kNone, kClimb, kFly, kYaw, kWait, kTakeoffWait, kGuard, kLand };
  /// kChoose: hovering, picking the touchdown point; kApproach: flying to it;
  /// kDescend: going down, watched; kRetreat: an aborted descent going back up.
  enum class LandStage { kChoose, kApproach, kDescend, kRetreat };
  /// A failsafe's flight after the mission it ended (or with none).
  enum class Maneuver { kNone, kReturnHome, kLand };
  void startStep();
  void updateStep();
  /// Advances the phase (of a step or of a manoeuvre); true when it is done.
  bool updateMotion();
  void checkSafety();
  void applyFailsafe(const SafetyEvent& e);
  void startManeuver(Maneuver m, const std::string& why);
  void updateManeuver();
  void pause();
  void resume();
  void holdAt(const Eigen::Vector3d& p);
  void finishStep();
  void failStep(const std::string& reason);
  void endMission(MissionStatus s, const std::string& reason);
  void hoverHere();
  void startClimb(double z_target);
  void startFly(const Eigen::Vector3d& target, double speed);
  void startYaw(double delta_rad);
  bool updateClimb();
  bool updateYaw();
  void startTakeoff(double altitude_m);
  /// Starts a turn, hover or scan where the vehicle is.
  void startInPlace(const Step& st);
  /// Where to move first before a step in place, off the ways people were seen
  /// walking (said); none when here is off them or nothing clearer is near.
  std::optional<Eigen::Vector3d> standAside(const Step& st);
  /// Where people were seen walking lately, each way drawn on to the walls.
  std::vector<Walkway> walkwaysSeen() const;
  /// A take-off or landing question asked now, in this site's geofence.
  TouchdownQuery groundQuery(const Eigen::Vector2d& asked, const Eigen::Vector2d& wanted,
                             const Eigen::Vector3d& here, double descent_s) const;
  bool updateTakeoffWait();
  bool updateGuard();
  /// A landing, by a step (`failsafe` false: it may give up) or a failsafe.
  void startLanding(bool failsafe);
  bool updateLanding();
  void chooseTouchdown();
  /// Before choosing where to land: turns toward the nearest person seen
  /// lately when they are out of view; true while still turning.
  bool lookBeforeLanding();
  /// The nearest place, open from here at the camera's height, that the camera
  /// has not seen lately and someone could walk in from before the descent
  /// ends (GroundParams::look_unseen_s); none when every such place was seen.
  std::optional<Eigen::Vector2d> unseenNearby() const;
  double descentTime(double z) const { return std::max(0.0, z) / params_.climb_speed_mps; }
  /// While a person holds the vehicle (waiting, guarding, a landing chosen
  /// again), the step's deadline moves on with the clock.
  void extendDeadline() { step_deadline_s_ += vehicle_.period(); }
  void emit(const std::string& type, const std::string& message,
            nlohmann::json data = nlohmann::json::object());
  void instantSkill(const Step& st);
  /// Says each fault the vehicle reports when it appears and when it clears.
  void reportFaults();

  vehicle::Vehicle& vehicle_;
  ExecutorParams params_;
  WorldInfo world_;
  SceneMemory memory_;
  std::vector<Step> steps_;
  int step_ = -1;
  MissionReport report_;
  std::vector<MissionEvent> out_;
  struct Pending {
    std::string type, message;
    nlohmann::json data;
    double t_s = 0.0;
  };
  std::optional<Pending> pending_brake_;
  std::vector<vehicle::Fault> faults_;  ///< as last reported
  bool landed_ = true;
  SafetyMonitor monitor_;
  bool paused_ = false;
  Maneuver maneuver_ = Maneuver::kNone;
  std::string maneuver_why_;  ///< "after the emergency stop", "battery low", ...
  Eigen::Vector3d home_ = Eigen::Vector3d::Zero();
  /// The heading "forward" means (snapshot().yaw_rad): the vehicle's at
  /// take-off, turned by each turn step; not where the autopilot turned it to
  /// look at someone or to fly, so that a script runs as it was validated.
  double frame_yaw_ = 0.0;
  /// Where the running mission's steps so far meant the vehicle to be: a
  /// move goes from here, not from wherever getting out of people's way left
  /// it. None before the first motion of a mission, and once landed.
  std::optional<Eigen::Vector3d> planned_;
  /// snapshot() with the position planned_ when there is one.
  VehicleSnapshot planning() const;

  // The active step.
  Phase phase_ = Phase::kNone;
  double step_started_s_ = 0.0, step_deadline_s_ = 0.0;
  Eigen::Vector3d hold_point_ = Eigen::Vector3d::Zero();
  double climb_z_ = 0.0, climb_target_z_ = 0.0;
  double yaw_ = 0.0, yaw_end_ = 0.0, yaw_step_ = 0.0;
  std::vector<Eigen::Vector3d> legs_;  ///< remaining targets of goto/move/fly_path/return_home
  double leg_speed_ = 0.0;
  bool land_after_legs_ = false;
  bool in_place_after_legs_ = false;  ///< the legs stand aside; the step in place follows
  double wait_until_s_ = 0.0;
  double waiting_since_s_ = -1.0;  ///< take-off or landing held back by people since
  double clear_since_s_ = -1.0;    ///< guarding: the column clear since
  struct Landing {
    LandStage stage = LandStage::kChoose;
    Eigen::Vector2d asked = Eigen::Vector2d::Zero();      ///< where it was asked to land
    Eigen::Vector2d wanted = Eigen::Vector2d::Zero();     ///< where it means to (asked, or moved)
    Eigen::Vector2d touchdown = Eigen::Vector2d::Zero();  ///< where it is landing
    int aborts = 0;
    bool failsafe = false;
    bool said_waiting = false;
    bool said_moved = false;
    double next_choice_s = 0.0;
    double still_since_s = -1.0;    ///< approaching: slow and near since
    double approach_until_s = 0.0;  ///< approaching: given up after this
    double retreat_until_s = 0.0;   ///< going back up: chosen again after this
    bool ignore_walkways = false;   ///< a point off them could not be reached
    bool looked = false;            ///< turned toward where people were
    double look_until_s = -1.0;     ///< turning toward them until the heading is reached or then
    double look_yaw_rad = 0.0;
  } landing_;
  double scan_start_s_ = -1.0, scan_end_s_ = -1.0;  ///< the last completed scan
};

}  // namespace sf::skills
