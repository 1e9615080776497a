#include "planner_core/perception/kalman_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>

namespace sf::perception {

ConstantVelocityKF::ConstantVelocityKF(const KalmanParams& params,
                                       const Eigen::Vector2d& first_position)
    : params_(params) {
  const double s2 = params.init_speed_sigma_mps * params.init_speed_sigma_mps;
  std::array<double, kMaxHypotheses> sigmas{};
  if (params.adaptive) {
    models_ = std::clamp(params.hypotheses, 1, kMaxHypotheses);
    const double lo = std::max(1e-4, params.meas_sigma_min_m);
    const double hi = std::max(lo, params.meas_sigma_max_m);
    for (int i = 0; i < models_; ++i)
      sigmas[static_cast<std::size_t>(i)] =
          models_ == 1 ? std::sqrt(lo * hi) : lo * std::pow(hi / lo, double(i) / (models_ - 1));
  } else {
    models_ = 1;
    sigmas[0] = params.meas_sigma_m;
  }
  for (int i = 0; i < models_; ++i) {
    Model& m = bank_[static_cast<std::size_t>(i)];
    m.r2 = sigmas[static_cast<std::size_t>(i)] * sigmas[static_cast<std::size_t>(i)];
    m.weight = 1.0 / models_;
    m.x << first_position, 0.0, 0.0;
    m.P.setZero();
    // The first position is as uncertain as this model says a measurement is.
    m.P.diagonal() << m.r2, m.r2, s2, s2;
  }
  mix();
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

ConstantVelocityKF ConstantVelocityKF::withState(ConstantVelocityKF kf, const Vec4& x) {
  // Every model moves by the same offset: the spread between them is kept.
  const Vec4 shift = x - kf.x_;
  for (int i = 0; i < kf.models_; ++i) kf.bank_[static_cast<std::size_t>(i)].x += shift;
  kf.x_ = x;
  return kf;
}

void ConstantVelocityKF::mix() {
  if (models_ == 1) {
    x_ = bank_[0].x;
    P_ = bank_[0].P;
    return;
  }
  x_.setZero();
  for (int i = 0; i < models_; ++i)
    x_ += bank_[static_cast<std::size_t>(i)].weight * bank_[static_cast<std::size_t>(i)].x;
  P_.setZero();
  for (int i = 0; i < models_; ++i) {
    const Model& m = bank_[static_cast<std::size_t>(i)];
    const Vec4 d = m.x - x_;
    P_ += m.weight * (m.P + d * d.transpose());
  }
}

double ConstantVelocityKF::meanMeasurementVariance() const {
  double r2 = 0;
  for (int i = 0; i < models_; ++i)
    r2 += bank_[static_cast<std::size_t>(i)].weight * bank_[static_cast<std::size_t>(i)].r2;
  return r2;
}

double ConstantVelocityKF::measurementSigma() const {
  return std::sqrt(meanMeasurementVariance());
}

Eigen::Matrix2d ConstantVelocityKF::innovationCovariance() const {
  return P_.topLeftCorner<2, 2>() + Eigen::Matrix2d::Identity() * meanMeasurementVariance();
}

void ConstantVelocityKF::predict(double dt) {
  if (dt <= 0.0) return;
  const Mat4 A = transition(dt);
  const Mat4 Q = processNoise(dt, params_.accel_noise_mps2);
  for (int i = 0; i < models_; ++i) {
    Model& m = bank_[static_cast<std::size_t>(i)];
    m.x = A * m.x;
    m.P = A * m.P * A.transpose() + Q;
  }
  mix();
}

double ConstantVelocityKF::mahalanobis2(const Eigen::Vector2d& z) const {
  const Eigen::Vector2d y = z - x_.head<2>();
  return y.dot(innovationCovariance().ldlt().solve(y));
}

double ConstantVelocityKF::update(const Eigen::Vector2d& z) {
  const double d2 = mahalanobis2(z);
  std::array<double, kMaxHypotheses> log_likelihood{};
  for (int i = 0; i < models_; ++i) {
    Model& m = bank_[static_cast<std::size_t>(i)];
    const Eigen::Vector2d y = z - m.x.head<2>();
    const Eigen::Matrix2d S = m.P.topLeftCorner<2, 2>() + Eigen::Matrix2d::Identity() * m.r2;
    const Eigen::LDLT<Eigen::Matrix2d> S_ldlt(S);
    log_likelihood[static_cast<std::size_t>(i)] =
        -0.5 * y.dot(S_ldlt.solve(y)) - 0.5 * std::log(S.determinant());
    // K = P H^T S^-1, with H = [I 0]
    const Eigen::Matrix<double, 4, 2> PHt = m.P.leftCols<2>();
    const Eigen::Matrix<double, 4, 2> K = S_ldlt.solve(PHt.transpose()).transpose();
    m.x += K * y;
    // Joseph form keeps P symmetric positive definite.
    Mat4 IKH = Mat4::Identity();
    IKH.leftCols<2>() -= K;
    m.P = IKH * m.P * IKH.transpose() + K * K.transpose() * m.r2;
  }
  if (models_ > 1) {
    // Bayes over the hypotheses, after a step of the switching prior.
    const double top = *std::max_element(log_likelihood.begin(), log_likelihood.begin() + models_);
    const double eps = std::clamp(params_.switch_probability, 0.0, 1.0);
    double total = 0;
    for (int i = 0; i < models_; ++i) {
      Model& m = bank_[static_cast<std::size_t>(i)];
      const double prior = (1 - eps) * m.weight + eps / models_;
      m.weight = prior * std::exp(log_likelihood[static_cast<std::size_t>(i)] - top);
      total += m.weight;
    }
    for (int i = 0; i < models_; ++i) bank_[static_cast<std::size_t>(i)].weight /= total;
  }
  mix();
  return d2;
}

}  // namespace sf::perception
