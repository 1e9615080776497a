#pragma once
// The vehicle the executor flies when no drone is attached: the simulated
// world, its camera, SimDetector and the autopilot, advanced one camera frame
// per tick. The executor sees what it would see on a drone (the estimated
// pose, the autopilot's tracks and events); ground truth (clearance,
// collision) is kept apart, for reports and tests.

#include "planner_core/autopilot/autopilot.hpp"
#include "planner_core/perception/sim_detector.hpp"
#include "sim/world.hpp"
#include "skills/skill_library.hpp"

#include <memory>
#include <optional>
#include <vector>

namespace sf::skills {

struct SimFlightOptions {
  std::uint64_t seed = 1;
  bool start_landed = true;  ///< on the floor below the scenario's start (else hovering there)
  /// Where to start instead of the scenario's start (a restarted server's last pose).
  std::optional<Eigen::Vector3d> start_position_m;
  std::optional<double> start_yaw_rad;
};

class SimFlight {
 public:
  SimFlight(const sim::Scenario& scenario, const SimFlightOptions& options = {});
  ~SimFlight();
  SimFlight(const SimFlight&) = delete;
  SimFlight& operator=(const SimFlight&) = delete;

  /// One camera period: the vehicle tracks the reference (the manual one when
  /// set, else the autopilot's), the camera captures, the autopilot steps.
  void tick();
  double time() const { return world_.time(); }
  double period() const { return 1.0 / world_.scenario().camera.rate_hz; }

  /// The vehicle's own estimate (the camera pose the autopilot also gets).
  autopilot::VehicleState state() const { return state_; }
  autopilot::Autopilot& pilot() { return *pilot_; }
  const autopilot::Autopilot& pilot() const { return *pilot_; }
  const sim::World& world() const { return world_; }
  const WorldInfo& info() const { return info_; }

  /// A reference that overrides the autopilot's (take-off, landing, turning).
  /// While it is set the autopilot is not in control and does not evade.
  void setManualReference(const std::optional<autopilot::Reference>& ref) {
    manual_ = ref;
    pilot_->setEvasionEnabled(!ref);
  }
  /// A heading that overrides the autopilot's while it keeps flying (turn, scan).
  void setYawOverride(const std::optional<double>& yaw_rad) { yaw_override_ = yaw_rad; }
  /// Fault injection: while on, the depth camera delivers no frames (the
  /// vehicle still knows its pose, as from odometry).
  void setCameraDropout(bool on) { camera_dropout_ = on; }
  /// Simulation time of the last depth frame the autopilot received.
  double lastFrameTime() const { return last_frame_s_; }
  /// Fault injection: a gust that sets the vehicle's velocity at once.
  void gust(const Eigen::Vector3d& velocity_mps);
  /// The autopilot's events of the last tick.
  const std::vector<autopilot::Event>& lastEvents() const { return events_; }

  // Ground truth, for reports and tests (the executor does not steer by it).
  sim::Clearance clearance() const { return world_.clearance(); }
  double minPersonClearance() const { return min_person_clearance_m_; }
  bool collided() const { return collided_; }
  double distanceFlown() const { return distance_m_; }

 private:
  sim::World world_;
  WorldInfo info_;
  perception::SimDetector* detector_ = nullptr;
  std::unique_ptr<autopilot::Autopilot> pilot_;
  std::vector<bool> is_person_;
  sim::CameraCapture capture_;
  autopilot::VehicleState state_;
  std::optional<autopilot::Reference> manual_;
  std::optional<double> yaw_override_;
  std::vector<autopilot::Event> events_;
  bool camera_dropout_ = false;
  double last_frame_s_ = 0.0;
  double min_person_clearance_m_ = 1e9;
  bool collided_ = false;
  double distance_m_ = 0.0;
};

/// SimDetector's noise as the scenario sets it (missions and benchmarks alike).
perception::SimDetectorParams simDetectorParams(const sim::Scenario& scenario, std::uint64_t seed);

/// The validation view of a scenario: geofence, landmarks, limits.
WorldInfo worldInfo(const sim::Scenario& scenario);

}  // namespace sf::skills
