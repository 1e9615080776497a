#pragma once
// Constant-velocity Kalman filter in the horizontal plane (paper eqs. 1-2):
// state x = [x, y, vx, vy], x_{t+1} = A x_t + w, z_t = H x_t + v, with A the
// constant-velocity transition over dt, H = [I 0], w white-noise acceleration
// (Bar-Shalom's discrete model, spectral density q) and v ~ N(0, r^2 I).

#include <Eigen/Core>

namespace sf::perception {

struct KalmanParams {
  double accel_noise_mps2 = 0.3;      ///< sigma of the unmodelled acceleration (sqrt of q), m/s^2
  double meas_sigma_m = 0.05;         ///< sigma of a centroid measurement per axis, m
  double init_speed_sigma_mps = 1.5;  ///< prior sigma of a new track's velocity per axis
};

class ConstantVelocityKF {
 public:
  using Vec4 = Eigen::Vector4d;
  using Mat4 = Eigen::Matrix4d;

  ConstantVelocityKF() = default;
  ConstantVelocityKF(const KalmanParams& params, const Eigen::Vector2d& first_position);

  /// Propagates state and covariance by dt seconds (dt >= 0).
  void predict(double dt);
  /// Fuses a position measurement; returns its squared Mahalanobis distance
  /// (computed before the update).
  double update(const Eigen::Vector2d& z);
  /// Squared Mahalanobis distance of z from the predicted measurement.
  double mahalanobis2(const Eigen::Vector2d& z) const;

  const Vec4& state() const { return x_; }
  const Mat4& covariance() const { return P_; }
  Eigen::Vector2d position() const { return x_.head<2>(); }
  Eigen::Vector2d velocity() const { return x_.tail<2>(); }

  /// A copy of `kf` with its state replaced (covariance kept).
  static ConstantVelocityKF withState(ConstantVelocityKF kf, const Vec4& x) {
    kf.x_ = x;
    return kf;
  }

  /// The transition A(dt) and process noise Q(dt) used by predict().
  static Mat4 transition(double dt);
  static Mat4 processNoise(double dt, double accel_sigma);

 private:
  KalmanParams params_;
  Vec4 x_ = Vec4::Zero();
  Mat4 P_ = Mat4::Identity();
};

}  // namespace sf::perception
