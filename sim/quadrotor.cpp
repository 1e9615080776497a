#include "sim/quadrotor.hpp"

#include "planner_core/geometry/pose.hpp"

#include <algorithm>
#include <cmath>

namespace sf::sim {

namespace {
Eigen::Vector3d clampNorm(const Eigen::Vector3d& v, double max_norm) {
  const double n = v.norm();
  return n > max_norm ? Eigen::Vector3d(v * (max_norm / n)) : v;
}
}  // namespace

QuadrotorModel::QuadrotorModel(const VehicleParams& limits, const TrackingGains& gains)
    : limits_(limits), gains_(gains) {}

void QuadrotorModel::step(const Setpoint& sp, double dt_s) {
  double remaining = dt_s;
  while (remaining > 1e-12) {
    const double h = std::min(gains_.substep_s, remaining);
    remaining -= h;
    const Eigen::Vector3d a_cmd = sp.accel_mps2 +
                                  gains_.position_gain * (sp.position_m - state_.position_m) +
                                  gains_.velocity_gain * (sp.velocity_mps - state_.velocity_mps);
    const Eigen::Vector3d a = clampNorm(a_cmd, limits_.max_accel_mps2);
    state_.velocity_mps = clampNorm(state_.velocity_mps + a * h, limits_.max_speed_mps);
    state_.position_m += state_.velocity_mps * h;  // semi-implicit Euler
    if (state_.position_m.z() < 0.0) {
      state_.position_m.z() = 0.0;
      state_.velocity_mps.z() = std::max(0.0, state_.velocity_mps.z());
    }
    const double yaw_err = geometry::wrapAngle(sp.yaw_rad - state_.yaw_rad);
    const double max_turn = limits_.max_yaw_rate_radps * h;
    state_.yaw_rad = geometry::wrapAngle(state_.yaw_rad + std::clamp(yaw_err, -max_turn, max_turn));
  }
}

}  // namespace sf::sim
