#include "planner_core/perception/kalman_filter.hpp"

#include "planner_core/util/rng.hpp"

#include <gtest/gtest.h>
#include <Eigen/Cholesky>

#include <cmath>

namespace sf::perception {
namespace {

// Steady-state gains of the alpha-beta filter for the discrete white-noise
// acceleration model (Kalata 1984): tracking index lambda = sigma_a dt^2 / sigma_m.
void alphaBeta(double lambda, double& alpha, double& beta) {
  const double r = std::sqrt(lambda * lambda + 8 * lambda);
  alpha = -(lambda * lambda + 8 * lambda - (lambda + 4) * r) / 8;
  beta = (lambda * lambda + 4 * lambda - lambda * r) / 4;
}

TEST(KalmanFilter, SteadyStateGainIsTheClosedFormAlphaBeta) {
  for (double accel : {0.3, 1.0, 5.0}) {
    KalmanParams p;
    p.accel_noise_mps2 = accel;
    p.meas_sigma_m = 0.05;
    const double dt = 1.0 / 30;
    ConstantVelocityKF kf(p, Eigen::Vector2d::Zero());
    for (int k = 1; k < 3000; ++k) {
      kf.predict(dt);
      kf.update(Eigen::Vector2d(k * dt, 0));
    }
    // After an update, K = P+ H^T R^-1.
    const double r2 = p.meas_sigma_m * p.meas_sigma_m;
    const double k_pos = kf.covariance()(0, 0) / r2, k_vel = kf.covariance()(2, 0) / r2;
    double alpha, beta;
    alphaBeta(accel * dt * dt / p.meas_sigma_m, alpha, beta);
    EXPECT_NEAR(k_pos, alpha, 1e-6 + 1e-4 * alpha) << accel;
    EXPECT_NEAR(k_vel * dt, beta, 1e-6 + 1e-4 * beta) << accel;
  }
}

TEST(KalmanFilter, ConvergesOnAConstantVelocityTarget) {
  ConstantVelocityKF kf(KalmanParams{}, Eigen::Vector2d(1, 2));
  const Eigen::Vector2d v(0.8, -0.6);
  for (int k = 1; k <= 300; ++k) {
    kf.predict(0.1);
    kf.update(Eigen::Vector2d(1, 2) + v * (k * 0.1));
  }
  EXPECT_NEAR((kf.velocity() - v).norm(), 0.0, 1e-3);
  EXPECT_NEAR((kf.position() - (Eigen::Vector2d(1, 2) + v * 30.0)).norm(), 0.0, 1e-3);
}

TEST(KalmanFilter, ErrorsMatchTheReportedCovariance) {
  // Consistency: the average normalized estimation error squared is the state dimension.
  KalmanParams p;
  p.accel_noise_mps2 = 0.5;
  p.meas_sigma_m = 0.05;
  util::Rng rng(3);
  double nees = 0;
  int n = 0;
  for (int run = 0; run < 40; ++run) {
    Eigen::Vector4d x(0, 0, 1, 0);
    const double dt = 1.0 / 30;
    ConstantVelocityKF kf(p,
                          x.head<2>() + Eigen::Vector2d(rng.normal(0, 0.05), rng.normal(0, 0.05)));
    for (int k = 1; k < 200; ++k) {
      // Truth follows the filter's own model: white-noise acceleration.
      const Eigen::Vector2d a(rng.normal(0, p.accel_noise_mps2), rng.normal(0, p.accel_noise_mps2));
      x.head<2>() += x.tail<2>() * dt + 0.5 * a * dt * dt;
      x.tail<2>() += a * dt;
      kf.predict(dt);
      kf.update(x.head<2>() + Eigen::Vector2d(rng.normal(0, 0.05), rng.normal(0, 0.05)));
      if (k > 100) {
        const Eigen::Vector4d e = kf.state() - x;
        nees += e.dot(kf.covariance().ldlt().solve(e));
        ++n;
      }
    }
  }
  EXPECT_NEAR(nees / n, 4.0, 0.4);
}

TEST(KalmanFilter, MahalanobisFlagsAJump) {
  ConstantVelocityKF kf(KalmanParams{}, Eigen::Vector2d::Zero());
  for (int k = 1; k < 60; ++k) {
    kf.predict(1.0 / 30);
    kf.update(Eigen::Vector2d::Zero());
  }
  kf.predict(1.0 / 30);
  EXPECT_LT(kf.mahalanobis2(Eigen::Vector2d(0.02, 0)), 1.0);
  EXPECT_GT(kf.mahalanobis2(Eigen::Vector2d(0.8, 0)), 100.0);
}

}  // namespace
}  // namespace sf::perception
