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

// A walk at 2.5 Hz that follows the filter's model (white-noise acceleration
// of the filter's sigma), observed with Gaussian noise of `sigma` per axis.
// Returns the filter's estimate of sigma; the velocity's error is averaged
// over the second half.
double estimatedSigmaAfterAWalk(const KalmanParams& p, double sigma, std::uint64_t seed,
                                double* velocity_sq_error = nullptr) {
  util::Rng rng(seed);
  Eigen::Vector2d x(0, 0), v(1.1, -0.4);
  const double dt = 0.4;
  ConstantVelocityKF kf(p, x + Eigen::Vector2d(rng.normal(0, sigma), rng.normal(0, sigma)));
  double sq = 0;
  for (int k = 1; k < 80; ++k) {
    const Eigen::Vector2d a(rng.normal(0, p.accel_noise_mps2), rng.normal(0, p.accel_noise_mps2));
    x += v * dt + 0.5 * a * dt * dt;
    v += a * dt;
    kf.predict(dt);
    kf.update(x + Eigen::Vector2d(rng.normal(0, sigma), rng.normal(0, sigma)));
    if (k >= 40) sq += (kf.velocity() - v).squaredNorm();
  }
  if (velocity_sq_error) *velocity_sq_error = sq;
  return kf.measurementSigma();
}

TEST(AdaptiveKalmanFilter, EstimatesTheNoiseItSees) {
  KalmanParams p;
  p.adaptive = true;
  for (double sigma : {0.015, 0.05, 0.2}) {
    double log_error = 0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed)
      log_error += std::abs(std::log(estimatedSigmaAfterAWalk(p, sigma, seed) / sigma));
    // Within a factor 1.6 on average (the bank's hypotheses are a factor 2.3 apart).
    EXPECT_LT(log_error / 10, std::log(1.6)) << sigma;
  }
}

TEST(AdaptiveKalmanFilter, IsAsGoodAsTheFilterToldTheTrueNoise) {
  // On white noise of a level it is not told, the bank's velocity is about as
  // good as that of the filter given the true sigma, and much better than a
  // filter given the wrong one.
  for (double sigma : {0.02, 0.2}) {
    KalmanParams adaptive;
    adaptive.adaptive = true;
    KalmanParams told, wrong;
    told.meas_sigma_m = sigma;
    wrong.meas_sigma_m = sigma < 0.1 ? 0.3 : 0.01;
    double e_adaptive = 0, e_told = 0, e_wrong = 0;
    for (std::uint64_t seed = 1; seed <= 30; ++seed) {
      double e = 0;
      estimatedSigmaAfterAWalk(adaptive, sigma, seed, &e);
      e_adaptive += e;
      estimatedSigmaAfterAWalk(told, sigma, seed, &e);
      e_told += e;
      estimatedSigmaAfterAWalk(wrong, sigma, seed, &e);
      e_wrong += e;
    }
    EXPECT_LT(e_adaptive, 1.15 * e_told) << sigma << ": " << e_adaptive << " vs " << e_told;
    EXPECT_LT(e_adaptive, 0.7 * e_wrong) << sigma << ": " << e_adaptive << " vs " << e_wrong;
  }
}

TEST(AdaptiveKalmanFilter, FollowsANoiseLevelThatChanges) {
  // Clean observations, then noisy ones: the estimate moves up with the noise
  // (the switching probability keeps the noisy hypotheses alive).
  KalmanParams p;
  p.adaptive = true;
  util::Rng rng(5);
  ConstantVelocityKF kf(p, Eigen::Vector2d::Zero());
  for (int k = 1; k < 200; ++k) {
    const double sigma = k < 100 ? 0.01 : 0.25;
    kf.predict(0.1);
    kf.update(Eigen::Vector2d(0.1 * k + rng.normal(0, sigma), rng.normal(0, sigma)));
    if (k == 99) EXPECT_LT(kf.measurementSigma(), 0.03);
  }
  EXPECT_GT(kf.measurementSigma(), 0.12);
}

TEST(AdaptiveKalmanFilter, OneHypothesisIsTheFixedFilter) {
  KalmanParams fixed;
  fixed.meas_sigma_m = 0.07;
  KalmanParams bank = fixed;
  bank.adaptive = true;
  bank.hypotheses = 1;
  bank.meas_sigma_min_m = bank.meas_sigma_max_m = 0.07;
  ConstantVelocityKF a(fixed, Eigen::Vector2d(1, 2)), b(bank, Eigen::Vector2d(1, 2));
  util::Rng rng(2);
  for (int k = 1; k < 50; ++k) {
    const Eigen::Vector2d z(1 + 0.05 * k + rng.normal(0, 0.07), 2 + rng.normal(0, 0.07));
    a.predict(1.0 / 30);
    b.predict(1.0 / 30);
    EXPECT_NEAR(a.update(z), b.update(z), 1e-9);
  }
  EXPECT_LT((a.state() - b.state()).norm(), 1e-12);
  EXPECT_LT((a.covariance() - b.covariance()).norm(), 1e-12);
}

TEST(AdaptiveKalmanFilter, WithStateMovesEveryModel) {
  KalmanParams p;
  p.adaptive = true;
  ConstantVelocityKF kf(p, Eigen::Vector2d::Zero());
  for (int k = 1; k < 20; ++k) {
    kf.predict(0.1);
    kf.update(Eigen::Vector2d(0.1 * k, 0.0));
  }
  const Eigen::Vector4d x(5, 6, -1, 0.5);
  ConstantVelocityKF moved = ConstantVelocityKF::withState(kf, x);
  EXPECT_LT((moved.state() - x).norm(), 1e-12);
  moved.predict(1.0);
  EXPECT_LT((moved.position() - Eigen::Vector2d(4, 6.5)).norm(), 1e-9);
  EXPECT_LT((moved.covariance() -
             [&] {
               ConstantVelocityKF c = kf;
               c.predict(1.0);
               return c.covariance();
             }())
                .norm(),
            1e-9);
}

}  // namespace
}  // namespace sf::perception
