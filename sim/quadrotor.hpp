#pragma once
// Quadrotor as a point mass with a heading, flown by a PD tracking controller
// that respects the vehicle's speed, acceleration and yaw-rate limits. Enough to
// follow a planner's reference trajectory the way a PX4 position controller would.

#include "sim/scenario.hpp"

#include <Eigen/Core>

namespace sf::sim {

struct QuadState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
};

/// A point of the reference trajectory: where to be, how fast, with what
/// feed-forward acceleration, and which way to look.
struct Setpoint {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;

  /// Hold position `p` with heading `yaw`.
  static Setpoint hover(const Eigen::Vector3d& p, double yaw) {
    return {p, {0, 0, 0}, {0, 0, 0}, yaw};
  }
};

struct TrackingGains {
  double position_gain = 6.0;  ///< 1/s^2, acceleration per metre of position error
  double velocity_gain = 4.5;  ///< 1/s, acceleration per m/s of velocity error
  double substep_s = 0.005;    ///< integration step
};

class QuadrotorModel {
 public:
  explicit QuadrotorModel(const VehicleParams& limits, const TrackingGains& gains = {});

  const QuadState& state() const { return state_; }
  void reset(const QuadState& s) { state_ = s; }

  /// Advances dt_s seconds tracking `sp`. The floor (z = 0) stops descent.
  void step(const Setpoint& sp, double dt_s);

 private:
  VehicleParams limits_;
  TrackingGains gains_;
  QuadState state_;
};

}  // namespace sf::sim
