#pragma once
// The vehicle's own state estimate as a visual-inertial odometry (VIO) gives it,
// simulated: the estimate lives in an odometry frame that drifts slowly from the
// world (a position and a heading random walk), and every reading carries white
// noise on position, velocity and yaw. Without camera frames the estimate is
// dead reckoning on the IMU: its velocity error walks off fast, and the position
// error it integrates stays in the frame after the camera returns. Drift is
// horizontal: the altitude comes from a downward rangefinder and carries white
// noise only.
// docs/simulator.md, "The vehicle's state estimate".

#include "sim/quadrotor.hpp"
#include "sim/scenario.hpp"

#include "planner_core/util/rng.hpp"

#include <Eigen/Core>

#include <cstdint>

namespace sf::sim {

class SimOdometry {
 public:
  /// `origin_m` is where the odometry frame starts equal to the world (the
  /// UAV's start); its heading drift turns the frame about that point.
  SimOdometry(const PoseNoiseParams& noise, const Eigen::Vector3d& origin_m, std::uint64_t seed);

  /// Advances the drift over dt_s seconds of flight from `before` to `after`
  /// (true states); `visual` says whether camera frames reached the odometry.
  void step(const QuadState& before, const QuadState& after, double dt_s, bool visual);

  /// The true state as the odometry reports it, white noise drawn from `sample_seed`.
  QuadState estimate(const QuadState& truth, std::uint64_t sample_seed) const;
  /// The true state in the odometry frame, without white noise.
  QuadState toOdometry(const QuadState& truth) const;
  /// A world point (e.g. a person's true position) in the odometry frame.
  Eigen::Vector3d pointToOdometry(const Eigen::Vector3d& p_world) const;
  /// A world direction or velocity in the odometry frame (rotated only).
  Eigen::Vector3d vectorToOdometry(const Eigen::Vector3d& v_world) const;
  /// A setpoint given in the odometry frame, in world coordinates: what the
  /// flight controller, closing its loop on the estimate, flies to.
  Setpoint toWorld(const Setpoint& sp) const;

  const Eigen::Vector3d& positionDrift() const { return offset_m_; }
  double yawDrift() const { return yaw_drift_rad_; }
  const Eigen::Vector3d& velocityError() const { return velocity_error_mps_; }

 private:
  Eigen::Vector3d rotate(const Eigen::Vector3d& v, double angle) const;

  PoseNoiseParams noise_;
  Eigen::Vector3d origin_m_;
  util::Rng rng_;
  Eigen::Vector3d offset_m_ = Eigen::Vector3d::Zero();            ///< frame translation
  double yaw_drift_rad_ = 0.0;                                    ///< frame heading
  Eigen::Vector3d velocity_error_mps_ = Eigen::Vector3d::Zero();  ///< dead reckoning's
};

}  // namespace sf::sim
