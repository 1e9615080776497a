#pragma once
// The vehicle flown when no drone is attached: the simulated world, its
// camera, a detector (SimDetector, or the depth-only UDepthDetector) and the
// autopilot, advanced one camera frame per tick, with the simulated battery.
// Through the Vehicle interface it shows only what a drone would (its pose
// estimate, the autopilot's tracks and events); the ground truth (clearance,
// collision, the world) is kept apart, for reports, benchmarks and tests.
// Missions, the server and the benchmarks all fly this one loop.

#include "planner_core/autopilot/autopilot.hpp"
#include "planner_core/perception/sim_detector.hpp"
#include "sim/world.hpp"
#include "vehicle/sim_battery.hpp"
#include "vehicle/vehicle.hpp"

#include <memory>
#include <optional>
#include <string_view>
#include <vector>

namespace sf::vehicle {

enum class SimDetectorKind {
  kSim,           ///< SimDetector, the scenario's `detector_noise` (the basic profile)
  kSimRealistic,  ///< SimDetector, the realistic profile (calibrated to the paper's NanoDet)
  kUDepth,        ///< UDepthDetector: depth only, no ground truth
};
/// "sim", "sim-realistic", "udepth".
const char* to_string(SimDetectorKind k);
std::optional<SimDetectorKind> simDetectorKindFromString(std::string_view name);

struct SimVehicleOptions {
  std::uint64_t seed = 1;
  bool start_landed = true;  ///< on the floor below the scenario's start (else hovering there)
  /// Where to start instead of the scenario's start (a restarted server's last pose).
  std::optional<Eigen::Vector3d> start_position_m;
  std::optional<double> start_yaw_rad;
  /// A goal to fly to from the first tick (benchmarks: in the air, going);
  /// without one the vehicle holds where it starts.
  std::optional<Eigen::Vector3d> goal_m;
  SimDetectorKind detector = SimDetectorKind::kSim;
  /// Replaces a SimDetector kind's noise (tests: a detector told a pillar is a person).
  std::optional<perception::SimDetectorParams> sim_detector_params;
  /// The autopilot's parameters; the scenario's vehicle limits (speed,
  /// acceleration, radius) replace the planner's, and the global OctoMap is
  /// off (it runs off the flight loop and is not needed to fly).
  autopilot::AutopilotParams autopilot;
  BatteryParams battery;
};

class SimVehicle final : public Vehicle {
 public:
  explicit SimVehicle(const sim::Scenario& scenario, const SimVehicleOptions& options = {});
  ~SimVehicle() override;
  SimVehicle(const SimVehicle&) = delete;
  SimVehicle& operator=(const SimVehicle&) = delete;

  // Vehicle
  void tick() override;
  double time() const override { return world_.time(); }
  double period() const override { return 1.0 / world_.scenario().camera.rate_hz; }
  autopilot::VehicleState state() const override { return state_; }
  double lastFrameTime() const override { return last_frame_s_; }
  double distanceFlown() const override { return distance_m_; }
  BatteryState battery() const override { return {battery_.percent(), battery_.powerW(), true}; }
  const Site& site() const override { return site_; }
  void setGoal(const Eigen::Vector3d& goal_m, double max_speed_mps = 0.0) override;
  void hold(const autopilot::VehicleState& at) override;
  void setHeading(double yaw_rad) override;
  void setManualReference(const std::optional<autopilot::Reference>& ref) override;
  void setYawOverride(const std::optional<double>& yaw_rad) override { yaw_override_ = yaw_rad; }
  double facingYaw() const override;
  void setArmed(bool armed) override { armed_ = armed; }
  autopilot::Mode mode() const override { return pilot_->mode(); }
  autopilot::Reference reference() const override { return pilot_->reference(time()); }
  std::optional<Eigen::Vector3d> goal() const override { return pilot_->goal(); }
  const geometry::UniformBspline& trajectory() const override { return pilot_->trajectory(); }
  const geometry::UniformBspline& searchTrajectory() const override {
    return pilot_->lastPlan().search_trajectory;
  }
  std::vector<Eigen::Vector2d> route() const override {
    return pilot_->route() ? pilot_->route().points : std::vector<Eigen::Vector2d>{};
  }
  std::vector<Eigen::Vector3d> wayOut() const override;
  std::vector<Eigen::Vector2d> unseenPlaces() const override {
    return pilot_->phantoms().sources();
  }
  const std::vector<perception::Track>& tracks() const override;
  const std::vector<planning::MovingObstacle>& predictedObstacles() const override {
    return pilot_->lastObstacles();
  }
  const perception::LocalMap& localMap() const override;
  const std::vector<autopilot::Event>& events() const override { return events_; }
  /// The injected faults: "camera_dropout" while the camera is cut.
  std::vector<Fault> faults() const override;

  // The simulator behind it: fault injection.
  /// While on, the depth camera delivers no frames (the vehicle still knows
  /// its pose, as from odometry).
  void setCameraDropout(bool on) { camera_dropout_ = on; }
  /// A gust that sets the vehicle's velocity at once.
  void gust(const Eigen::Vector3d& velocity_mps);
  /// The pack's charge (tests, fault injection, a restarted server's last state).
  void setBatteryPercent(double percent) { battery_.setPercent(percent); }

  // Ground truth, for reports, benchmarks and tests (nothing flies by it).
  const sim::World& world() const { return world_; }
  /// The onboard autopilot itself (benchmarks read its timings).
  const autopilot::Autopilot& pilot() const { return *pilot_; }
  sim::Clearance clearance() const { return world_.clearance(); }
  /// The last camera capture with its ground truth (the instance mask).
  const sim::CameraCapture& lastCapture() const { return capture_; }
  double minPersonClearance() const { return min_person_clearance_m_; }
  bool collided() const { return collided_; }

 private:
  sim::World world_;
  Site site_;
  perception::SimDetector* sim_detector_ = nullptr;  ///< null with UDepthDetector
  std::unique_ptr<autopilot::Autopilot> pilot_;
  std::vector<perception::TruthClass> truth_classes_;
  sim::CameraCapture capture_;
  autopilot::VehicleState state_;
  std::optional<autopilot::Reference> manual_;
  std::optional<double> yaw_override_;
  std::vector<autopilot::Event> events_;
  SimBattery battery_;
  bool armed_ = false;
  bool camera_dropout_ = false;
  double last_frame_s_ = 0.0;
  double min_person_clearance_m_ = 1e9;
  bool collided_ = false;
  double distance_m_ = 0.0;
};

/// SimDetector's noise as the scenario sets it (missions and benchmarks alike).
perception::SimDetectorParams simDetectorParams(const sim::Scenario& scenario, std::uint64_t seed);
/// The detector a simulated flight of this kind uses (a SimDetector is fed by
/// feedGroundTruth()).
std::unique_ptr<perception::Detector> makeSimDetector(SimDetectorKind kind,
                                                      const sim::Scenario& scenario,
                                                      std::uint64_t seed);
/// What each instance id of the world is, as SimDetector's ground truth.
std::vector<perception::TruthClass> truthClasses(const sim::World& world);
/// Hands a capture's ground truth to `detector` when it is a SimDetector.
void feedGroundTruth(perception::Detector& detector, const sim::CameraCapture& capture,
                     const std::vector<perception::TruthClass>& classes);

/// The site a scenario describes: geofence, speed limit, landmarks.
Site siteOf(const sim::Scenario& scenario);

}  // namespace sf::vehicle
