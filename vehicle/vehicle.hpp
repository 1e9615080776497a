#pragma once
// The seam a drone plugs into: what the mission executor, the safety monitor
// and the feedback know of the vehicle they fly. A Vehicle advances one sensor
// period per tick(); it has its own state estimate, follows the references it
// is given (a goal the onboard autopilot flies to while avoiding people, a
// hold, a manual reference, a heading), and reports what it perceives (tracks,
// the autopilot's events) and its battery. Nothing here says whether it is
// simulated: SimVehicle is the simulator behind this interface; a real link
// (PX4 offboard over MAVLink) implements the same calls.
//
// Threading: a Vehicle is owned and called by one thread (the flight loop).

#include "planner_core/autopilot/autopilot.hpp"
#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/tracker.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace sf::vehicle {

/// A named place of the site (for "fly to the door").
struct Landmark {
  std::string name;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  std::string description;
};

/// The area the vehicle flies in, as its operator describes it.
struct Site {
  geometry::Aabb geofence;
  double max_speed_mps = 1.5;  ///< the airframe's limit, as configured
  std::vector<Landmark> landmarks;
};

struct BatteryState {
  double percent = 100.0;  ///< 0..100
  double power_w = 0.0;    ///< drawn now
  bool simulated = false;  ///< a model, not a measurement
};

/// Something wrong the vehicle reports of itself (a flight controller's health:
/// a sensor, the link, the estimator), by a stable code.
struct Fault {
  std::string code;     ///< e.g. "camera_dropout"
  std::string message;  ///< in words, for the user
};

class Vehicle {
 public:
  virtual ~Vehicle() = default;

  // --- time ---
  /// One sensor period: the vehicle flies its reference, perceives, and the
  /// onboard autopilot steps. Afterwards events() holds that period's events.
  virtual void tick() = 0;
  /// Seconds on the vehicle's clock (simulated time for SimVehicle).
  virtual double time() const = 0;
  /// Seconds per tick (the camera's frame period).
  virtual double period() const = 0;

  // --- what it knows of itself ---
  /// The vehicle's own state estimate (never ground truth).
  virtual autopilot::VehicleState state() const = 0;
  /// The heading it faces as its autopilot means it, without the glances of
  /// looking around in place (what "forward" and "turn right" start from).
  virtual double facingYaw() const { return state().yaw_rad; }
  /// When the last depth frame reached the autopilot (a dropout stops it).
  virtual double lastFrameTime() const = 0;
  /// Distance flown since start, by odometry.
  virtual double distanceFlown() const = 0;
  virtual BatteryState battery() const = 0;
  virtual const Site& site() const = 0;

  // --- references ---
  /// The autopilot flies to the goal (avoiding people and the map); 0: its own
  /// speed limit.
  virtual void setGoal(const Eigen::Vector3d& goal_m, double max_speed_mps = 0.0) = 0;
  /// The autopilot holds at `at` (hovering; it moves out of a walker's way).
  virtual void hold(const autopilot::VehicleState& at) = 0;
  /// The heading the autopilot turns to when nothing else needs the camera.
  virtual void setHeading(double yaw_rad) = 0;
  /// A reference that overrides the autopilot's (climb, descent, turning in
  /// place); while set, the autopilot is not in control and does not evade.
  virtual void setManualReference(const std::optional<autopilot::Reference>& ref) = 0;
  /// A heading that overrides the autopilot's while it keeps flying (turn, scan).
  virtual void setYawOverride(const std::optional<double>& yaw_rad) = 0;
  /// Motors on (in the air or taking off) or off (on the ground).
  virtual void setArmed(bool armed) = 0;

  // --- the onboard autopilot ---
  virtual autopilot::Mode mode() const = 0;
  /// The autopilot's reference now (where it is taking the vehicle).
  virtual autopilot::Reference reference() const = 0;
  virtual std::optional<Eigen::Vector3d> goal() const = 0;
  /// The trajectory being flown and the search curve it was optimized from.
  virtual const geometry::UniformBspline& trajectory() const = 0;
  virtual const geometry::UniformBspline& searchTrajectory() const = 0;
  /// For drawing, what the onboard planner shows of its reasoning; a vehicle
  /// whose autopilot does not say (a PX4 airframe) leaves them empty.
  /// The route to the goal the local goals are taken from (xy, metres).
  virtual std::vector<Eigen::Vector2d> route() const { return {}; }
  /// The committed way out of the trajectory flown, from now: a short stretch
  /// along it, then braking in a straight line to a stop.
  virtual std::vector<Eigen::Vector3d> wayOut() const { return {}; }
  /// Where a person the camera has not ruled out could be (xy cell centres).
  virtual std::vector<Eigen::Vector2d> unseenPlaces() const { return {}; }

  // --- what it perceives ---
  /// The tracker's tracks (tentative ones included; see TrackStatus).
  virtual const std::vector<perception::Track>& tracks() const = 0;
  /// People's predicted positions, as the last plan avoided them.
  virtual const std::vector<planning::MovingObstacle>& predictedObstacles() const = 0;
  /// The static map around the vehicle.
  virtual const perception::LocalMap& localMap() const = 0;
  /// The autopilot's events of the last tick.
  virtual const std::vector<autopilot::Event>& events() const = 0;
  /// The faults it reports now; empty when healthy. The executor says each when
  /// it appears and when it clears; the failsafes act on what they measure.
  virtual std::vector<Fault> faults() const = 0;
};

}  // namespace sf::vehicle
