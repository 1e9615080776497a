#include "sim/odometry.hpp"

#include <cmath>

namespace sf::sim {

SimOdometry::SimOdometry(const PoseNoiseParams& noise, const Eigen::Vector3d& origin_m,
                         std::uint64_t seed)
    : noise_(noise), origin_m_(origin_m), rng_(seed) {}

Eigen::Vector3d SimOdometry::rotate(const Eigen::Vector3d& v, double angle) const {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()};
}

void SimOdometry::step(const QuadState& before, const QuadState& after, double dt_s, bool visual) {
  if (dt_s <= 0.0) return;
  // Position drift: a random walk in time and in distance flown, per axis.
  const double flown = (after.position_m - before.position_m).norm();
  const double sigma = std::sqrt(noise_.drift_m_per_sqrt_s * noise_.drift_m_per_sqrt_s * dt_s +
                                 noise_.drift_m_per_sqrt_m * noise_.drift_m_per_sqrt_m * flown);
  // Horizontal only: the altitude comes from a downward rangefinder (white noise).
  for (int k = 0; k < 2; ++k) offset_m_[k] += rng_.normal(0.0, sigma);
  yaw_drift_rad_ += rng_.normal(0.0, noise_.yaw_drift_rad_per_sqrt_s * std::sqrt(dt_s));
  if (visual) {
    // Frames bound the velocity again; what the error carried into the position stays.
    velocity_error_mps_ *= std::exp(-dt_s / noise_.recovery_s);
  } else {
    const double walk = noise_.dead_reckoning_mps_per_sqrt_s * std::sqrt(dt_s);
    for (int k = 0; k < 2; ++k) velocity_error_mps_[k] += rng_.normal(0.0, walk);
  }
  offset_m_ += velocity_error_mps_ * dt_s;
}

Eigen::Vector3d SimOdometry::pointToOdometry(const Eigen::Vector3d& p) const {
  return origin_m_ + rotate(p - origin_m_, yaw_drift_rad_) + offset_m_;
}

Eigen::Vector3d SimOdometry::vectorToOdometry(const Eigen::Vector3d& v) const {
  return rotate(v, yaw_drift_rad_);
}

QuadState SimOdometry::toOdometry(const QuadState& truth) const {
  QuadState e;
  e.position_m = pointToOdometry(truth.position_m);
  e.velocity_mps = vectorToOdometry(truth.velocity_mps) + velocity_error_mps_;
  e.yaw_rad = truth.yaw_rad + yaw_drift_rad_;
  return e;
}

QuadState SimOdometry::estimate(const QuadState& truth, std::uint64_t sample_seed) const {
  QuadState e = toOdometry(truth);
  util::Rng rng(sample_seed);
  for (int k = 0; k < 3; ++k) e.position_m[k] += rng.normal(0.0, noise_.position_sigma_m);
  for (int k = 0; k < 3; ++k) e.velocity_mps[k] += rng.normal(0.0, noise_.velocity_sigma_mps);
  e.yaw_rad += rng.normal(0.0, noise_.yaw_sigma_rad);
  return e;
}

Setpoint SimOdometry::toWorld(const Setpoint& sp) const {
  Setpoint w;
  w.position_m = origin_m_ + rotate(sp.position_m - offset_m_ - origin_m_, -yaw_drift_rad_);
  w.velocity_mps = rotate(sp.velocity_mps - velocity_error_mps_, -yaw_drift_rad_);
  w.accel_mps2 = rotate(sp.accel_mps2, -yaw_drift_rad_);
  w.yaw_rad = sp.yaw_rad - yaw_drift_rad_;
  return w;
}

}  // namespace sf::sim
