#pragma once
// Constant-velocity Kalman filter in the horizontal plane (paper eqs. 1-2):
// state x = [x, y, vx, vy], x_{t+1} = A x_t + w, z_t = H x_t + v, with A the
// constant-velocity transition over dt, H = [I 0], w white-noise acceleration
// (Bar-Shalom's discrete model, spectral density q) and v ~ N(0, r^2 I).
//
// The measurement noise r of a real detector is rarely known, and it matters:
// too large and the filter lags a person who turns (on smooth tracks it then
// forecasts worse than the last two points); too small and it passes the
// jitter on as velocity. With `adaptive`, the filter runs a bank of the same
// model under several r (geometric from meas_sigma_min_m to meas_sigma_max_m)
// and weighs each by how well it predicted the measurements so far: the
// likelihood of its innovations (multiple-model adaptive estimation, Magill
// 1965; Bar-Shalom, Li & Kirubarajan 2001, ch. 11). A small switching
// probability keeps every hypothesis alive, so the weights follow a noise
// level that changes (a person walking away from the camera). state() and
// covariance() are the mixture's moments; measurementSigma() is the r the
// filter now believes.

#include <Eigen/Core>

#include <array>

namespace sf::perception {

struct KalmanParams {
  double accel_noise_mps2 = 0.3;      ///< sigma of the unmodelled acceleration (sqrt of q), m/s^2
  double meas_sigma_m = 0.05;         ///< sigma of a centroid measurement per axis, m
  double init_speed_sigma_mps = 1.5;  ///< prior sigma of a new track's velocity per axis
  /// Estimate r from the innovations instead of taking meas_sigma_m as known.
  bool adaptive = false;
  double meas_sigma_min_m = 0.01;    ///< the bank's smallest hypothesis of r, m
  double meas_sigma_max_m = 0.3;     ///< ... and its largest
  int hypotheses = 5;                ///< models in the bank (at most kMaxHypotheses)
  double switch_probability = 0.02;  ///< per update, of the noise level changing
};

class ConstantVelocityKF {
 public:
  using Vec4 = Eigen::Vector4d;
  using Mat4 = Eigen::Matrix4d;

  static constexpr int kMaxHypotheses = 8;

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
  /// The measurement sigma the filter works with: meas_sigma_m, or with
  /// `adaptive` the weighted estimate of the bank (sqrt of the mean r^2).
  double measurementSigma() const;

  /// A copy of `kf` with its state replaced (covariance kept).
  static ConstantVelocityKF withState(ConstantVelocityKF kf, const Vec4& x);

  /// The transition A(dt) and process noise Q(dt) used by predict().
  static Mat4 transition(double dt);
  static Mat4 processNoise(double dt, double accel_sigma);

 private:
  struct Model {
    Vec4 x = Vec4::Zero();
    Mat4 P = Mat4::Identity();
    double r2 = 0.0;      ///< this model's measurement variance per axis
    double weight = 1.0;  ///< posterior probability that this r is the true one
  };

  /// Recomputes x_ and P_ as the moments of the weighted bank.
  void mix();
  /// The bank's r^2, weighted by the models' probabilities.
  double meanMeasurementVariance() const;
  /// The mixture's predicted-measurement covariance.
  Eigen::Matrix2d innovationCovariance() const;

  KalmanParams params_;
  std::array<Model, kMaxHypotheses> bank_{};
  int models_ = 1;
  Vec4 x_ = Vec4::Zero();
  Mat4 P_ = Mat4::Identity();
};

}  // namespace sf::perception
