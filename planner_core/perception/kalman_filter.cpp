#include "planner_core/perception/kalman_filter.hpp"

#include <Eigen/Cholesky>

namespace sf::perception {

ConstantVelocityKF::ConstantVelocityKF(const KalmanParams& params,
                                       const Eigen::Vector2d& first_position)
    : params_(params) {
  x_ << first_position, 0.0, 0.0;
  P_.setZero();
  const double r2 = params.meas_sigma_m * params.meas_sigma_m;
  const double s2 = params.init_speed_sigma_mps * params.init_speed_sigma_mps;
  P_.diagonal() << r2, r2, s2, s2;
}

ConstantVelocityKF::Mat4 ConstantVelocityKF::transition(double dt) {
  Mat4 A = Mat4::Identity();
  A(0, 2) = A(1, 3) = dt;
  return A;
}

ConstantVelocityKF::Mat4 ConstantVelocityKF::processNoise(double dt, double accel_sigma) {
  const double q = accel_sigma * accel_sigma;
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  Mat4 Q = Mat4::Zero();
  for (int a = 0; a < 2; ++a) {
    Q(a, a) = dt4 / 4 * q;
    Q(a, a + 2) = Q(a + 2, a) = dt3 / 2 * q;
    Q(a + 2, a + 2) = dt2 * q;
  }
  return Q;
}

void ConstantVelocityKF::predict(double dt) {
  if (dt <= 0.0) return;
  const Mat4 A = transition(dt);
  x_ = A * x_;
  P_ = A * P_ * A.transpose() + processNoise(dt, params_.accel_noise_mps2);
}

double ConstantVelocityKF::mahalanobis2(const Eigen::Vector2d& z) const {
  const Eigen::Vector2d y = z - x_.head<2>();
  const Eigen::Matrix2d S = P_.topLeftCorner<2, 2>() + Eigen::Matrix2d::Identity() *
                                                           params_.meas_sigma_m *
                                                           params_.meas_sigma_m;
  return y.dot(S.ldlt().solve(y));
}

double ConstantVelocityKF::update(const Eigen::Vector2d& z) {
  const Eigen::Vector2d y = z - x_.head<2>();
  const Eigen::Matrix2d S = P_.topLeftCorner<2, 2>() + Eigen::Matrix2d::Identity() *
                                                           params_.meas_sigma_m *
                                                           params_.meas_sigma_m;
  const Eigen::LDLT<Eigen::Matrix2d> S_ldlt(S);
  const double d2 = y.dot(S_ldlt.solve(y));
  // K = P H^T S^-1, with H = [I 0]
  const Eigen::Matrix<double, 4, 2> PHt = P_.leftCols<2>();
  const Eigen::Matrix<double, 4, 2> K = S_ldlt.solve(PHt.transpose()).transpose();
  x_ += K * y;
  // Joseph form keeps P symmetric positive definite.
  Eigen::Matrix<double, 4, 4> IKH = Mat4::Identity();
  IKH.leftCols<2>() -= K;
  const double r2 = params_.meas_sigma_m * params_.meas_sigma_m;
  P_ = IKH * P_ * IKH.transpose() + K * K.transpose() * r2;
  return d2;
}

}  // namespace sf::perception
