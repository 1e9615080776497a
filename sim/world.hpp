#pragma once
// The simulated world: explicit simulated time, people on their paths, the
// quadrotor, ground-truth clearance and collision, and the RGB-D camera on the
// UAV. The planner only ever sees what `captureFrame()` returns.

#include "planner_core/sensor/rgbd_frame.hpp"
#include "sim/odometry.hpp"
#include "sim/pedestrian.hpp"
#include "sim/quadrotor.hpp"
#include "sim/rgbd_renderer.hpp"
#include "sim/scenario.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace sf::sim {

/// An object of the world as the instance mask names it.
struct ObjectInfo {
  std::uint16_t id = 0;  ///< value in the mask; 0 = nothing
  std::string name;
  ObjectClass cls = ObjectClass::kNone;
};

/// Ground-truth distances from the UAV's collision sphere (surface to surface;
/// negative or zero means they touch).
struct Clearance {
  double to_people_m = 1e9;  ///< nearest pedestrian body
  double to_static_m = 1e9;  ///< nearest wall, pillar or box (the floor not included)
  int nearest_person = -1;   ///< index into people(), -1 when there are none
  bool collision() const { return to_people_m <= 0.0 || to_static_m <= 0.0; }
};

/// One camera capture: the sensor frame a drone would deliver, plus the
/// simulator's ground truth for the same instant.
struct CameraCapture {
  sensor::RgbdFrame frame;                 ///< what perception gets (the estimated pose)
  QuadState estimate;                      ///< the odometry's state at the frame (frame's pose)
  sensor::Image<std::uint16_t> object_id;  ///< ground-truth instance mask
  Eigen::Isometry3d T_world_camera_true = Eigen::Isometry3d::Identity();
};

class World {
 public:
  World(Scenario scenario, std::uint64_t seed);

  const Scenario& scenario() const { return scenario_; }
  std::uint64_t seed() const { return seed_; }
  double time() const { return time_s_; }

  /// Advances time by dt_s: people walk, the UAV tracks `sp` (world frame), the
  /// odometry drifts.
  void step(const Setpoint& sp, double dt_s);
  /// The vehicle's odometry (state estimate; docs/simulator.md). A planner's
  /// setpoint is in its frame: `odometry().toWorld(sp)` is what the UAV flies.
  const SimOdometry& odometry() const { return odometry_; }
  /// The odometry's reading now, between frames (white noise seeded by the step count).
  QuadState estimatedState() const;
  /// Whether camera frames reach the odometry; without them it dead-reckons.
  void setVisualOdometry(bool on) { visual_odometry_ = on; }
  /// Jumps to time t_s without moving the UAV (people follow their paths).
  void setTime(double t_s);

  const QuadState& uav() const { return quad_.state(); }
  void setUav(const QuadState& s) { quad_.reset(s); }

  /// People's states at the current time.
  const std::vector<PersonState>& people() const { return people_now_; }
  const std::vector<ObjectInfo>& objects() const { return objects_; }
  /// Mask id of person i.
  std::uint16_t personObjectId(std::size_t i) const {
    return first_person_id_ + static_cast<std::uint16_t>(i);
  }
  /// Person i's path and body (the body as set in the scenario or drawn by the seed).
  const PedestrianPath& personPath(std::size_t i) const { return paths_[i]; }

  Clearance clearance() const;

  /// Camera pose of the UAV's forward-looking camera (ground truth).
  Eigen::Isometry3d cameraPose() const;
  /// Renders the camera at the current time. Frame `sequence` (a counter kept
  /// by the world) and the seed fix the depth and pose noise.
  CameraCapture captureFrame();
  /// As captureFrame(), but reusing `out`'s buffers (no allocation per frame).
  void captureFrame(CameraCapture& out);
  /// Sets the next frame's sequence number (e.g. to render time t as frame t * rate).
  void setFrameSequence(std::int64_t seq) { sequence_ = seq; }

 private:
  void updatePeople();

  Scenario scenario_;
  std::uint64_t seed_;
  double time_s_ = 0.0;
  std::int64_t sequence_ = 0;
  std::uint64_t steps_ = 0;
  std::vector<PedestrianPath> paths_;
  std::vector<PersonState> people_now_;
  QuadrotorModel quad_;
  SimOdometry odometry_;
  bool visual_odometry_ = true;
  RgbdRenderer renderer_;
  std::vector<ObjectInfo> objects_;
  std::vector<Face> static_faces_;
  std::vector<Face> faces_;  ///< static faces followed by people's, rebuilt per frame
  std::uint16_t first_person_id_ = 0;
  RenderOutput render_buffer_;
};

}  // namespace sf::sim
