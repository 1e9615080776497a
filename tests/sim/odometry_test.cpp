// The simulated visual-inertial odometry: drift statistics against their
// configured intensities, dead reckoning without frames, and the frame change
// the flight controller closes its loop through.

#include "sim/odometry.hpp"
#include "sim/quadrotor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace sf::sim {
namespace {

constexpr double kDt = 1.0 / 30;

PoseNoiseParams only(auto set) {
  PoseNoiseParams n{0, 0, 0, 0, 0, 0, 0, 0.5};
  set(n);
  return n;
}

// Per-axis standard deviation of a set of 3-vectors about zero.
double axisSigma(const std::vector<Eigen::Vector3d>& v, int axes = 3) {
  double s2 = 0;
  for (const auto& x : v) s2 += x.head(axes).squaredNorm();
  return std::sqrt(s2 / (axes * static_cast<double>(v.size())));
}

TEST(SimOdometry, HoveringDriftsAsARandomWalkInTime) {
  const PoseNoiseParams n = only([](PoseNoiseParams& p) {
    p.drift_m_per_sqrt_s = 0.005;
    p.yaw_drift_rad_per_sqrt_s = 0.002;
  });
  QuadState still;
  std::vector<Eigen::Vector3d> offsets;
  double yaw2 = 0;
  const int runs = 400, steps = 3000;  // 100 s each
  for (int r = 0; r < runs; ++r) {
    SimOdometry odo(n, Eigen::Vector3d::Zero(), 1000 + r);
    for (int k = 0; k < steps; ++k) odo.step(still, still, kDt, true);
    offsets.push_back(odo.positionDrift());
    yaw2 += odo.yawDrift() * odo.yawDrift();
  }
  // sigma after T seconds = intensity * sqrt(T); se of sigma ~2.5 % (800 / 400 samples: 3.5 %).
  EXPECT_NEAR(axisSigma(offsets, 2), 0.005 * 10.0, 0.05 * 0.08);
  for (const auto& o : offsets) EXPECT_EQ(o.z(), 0.0);  // altitude: the rangefinder's
  EXPECT_NEAR(std::sqrt(yaw2 / runs), 0.002 * 10.0, 0.02 * 0.12);
}

TEST(SimOdometry, FlyingDriftsWithTheDistanceFlown) {
  const PoseNoiseParams n = only([](PoseNoiseParams& p) { p.drift_m_per_sqrt_m = 0.03; });
  std::vector<Eigen::Vector3d> offsets;
  for (int r = 0; r < 400; ++r) {
    SimOdometry odo(n, Eigen::Vector3d::Zero(), 5000 + r);
    QuadState a, b;
    for (int k = 0; k < 500; ++k) {  // 25 m at 1.5 m/s
      b.position_m = a.position_m + Eigen::Vector3d(0.05, 0, 0);
      odo.step(a, b, kDt, true);
      a = b;
    }
    offsets.push_back(odo.positionDrift());
  }
  EXPECT_NEAR(axisSigma(offsets, 2), 0.03 * 5.0, 0.15 * 0.08);
}

TEST(SimOdometry, WithoutFramesItDeadReckonsAndKeepsWhatItIntegrated) {
  const PoseNoiseParams n = only([](PoseNoiseParams& p) {
    p.dead_reckoning_mps_per_sqrt_s = 0.05;
    p.recovery_s = 0.5;
  });
  QuadState still;
  std::vector<Eigen::Vector3d> vel, pos, pos_after, vel_after;
  for (int r = 0; r < 400; ++r) {
    SimOdometry odo(n, Eigen::Vector3d::Zero(), 9000 + r);
    for (int k = 0; k < 120; ++k) odo.step(still, still, kDt, false);  // 4 s without frames
    vel.push_back(odo.velocityError());
    pos.push_back(odo.positionDrift());
    for (int k = 0; k < 90; ++k) odo.step(still, still, kDt, true);  // 3 s with frames again
    vel_after.push_back(odo.velocityError());
    pos_after.push_back(odo.positionDrift());
  }
  // Velocity error: a random walk, sigma 0.05 * sqrt(4) = 0.10 m/s per axis.
  EXPECT_NEAR(axisSigma(vel, 2), 0.10, 0.10 * 0.08);
  // Position: its integral, sigma 0.05 * 4^1.5 / sqrt(3) = 0.23 m per axis.
  EXPECT_NEAR(axisSigma(pos, 2), 0.05 * 8.0 / std::sqrt(3.0), 0.23 * 0.1);
  // With frames the velocity error decays (e^-6 of it is left) ...
  EXPECT_LT(axisSigma(vel_after, 2), 0.01 * 0.10);
  // ... and the position keeps what was integrated, plus the decaying tail (~0.5 s x error).
  EXPECT_GT(axisSigma(pos_after, 2), axisSigma(pos, 2));
  EXPECT_LT(axisSigma(pos_after, 2), axisSigma(pos, 2) + 0.10 * 0.5 * 1.5);
}

TEST(SimOdometry, SetpointsInItsFrameLandWhereTheEstimateSaysTheyAre) {
  PoseNoiseParams n = only([](PoseNoiseParams& p) {
    p.drift_m_per_sqrt_s = 0.05;
    p.yaw_drift_rad_per_sqrt_s = 0.05;
    p.dead_reckoning_mps_per_sqrt_s = 0.2;
  });
  SimOdometry odo(n, Eigen::Vector3d(1, 2, 1), 77);
  QuadState still;
  for (int k = 0; k < 300; ++k) odo.step(still, still, kDt, k > 200);  // drift, some dead reckoning
  ASSERT_GT(odo.positionDrift().norm(), 0.05);
  ASSERT_GT(std::abs(odo.yawDrift()), 0.01);
  // toWorld undoes toOdometry.
  QuadState truth{Eigen::Vector3d(4, -1, 1.5), Eigen::Vector3d(0.7, 0.2, -0.1), 0.4};
  const QuadState e = odo.toOdometry(truth);
  const Setpoint w =
      odo.toWorld({e.position_m, e.velocity_mps, Eigen::Vector3d(0.3, 0, 0), e.yaw_rad});
  EXPECT_TRUE(w.position_m.isApprox(truth.position_m, 1e-12));
  EXPECT_TRUE(w.velocity_mps.isApprox(truth.velocity_mps, 1e-12));
  EXPECT_NEAR(w.yaw_rad, truth.yaw_rad, 1e-12);
  EXPECT_NEAR(w.accel_mps2.norm(), 0.3, 1e-12);
  // Closed loop: the quadrotor flies the odometry-frame hover point; afterwards the
  // estimate (without white noise) is at it, and the truth is off by the drift.
  QuadrotorModel quad(VehicleParams{});
  quad.reset(truth);
  const Eigen::Vector3d target(3, 0, 1.2);
  // (The frame held still here; the dead reckoning's velocity error has decayed to ~1e-3.)
  ASSERT_LT(odo.velocityError().norm(), 0.002);
  for (int k = 0; k < 300; ++k) quad.step(odo.toWorld(Setpoint::hover(target, 0.0)), kDt);
  EXPECT_LT((odo.toOdometry(quad.state()).position_m - target).norm(), 0.01);
  EXPECT_GT((quad.state().position_m - target).norm(), 0.05);
}

}  // namespace
}  // namespace sf::sim
