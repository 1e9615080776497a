#include "sim/quadrotor.hpp"

#include "planner_core/geometry/pose.hpp"

#include <gtest/gtest.h>

namespace sf::sim {
namespace {

TEST(Quadrotor, ReachesAndHoldsASetpoint) {
  QuadrotorModel quad(VehicleParams{});
  quad.reset({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero(), 0.0});
  const auto sp = Setpoint::hover(Eigen::Vector3d(3, -1, 1.5), 1.0);
  for (int k = 0; k < 30 * 10; ++k) quad.step(sp, 1.0 / 30);
  EXPECT_NEAR((quad.state().position_m - sp.position_m).norm(), 0.0, 1e-3);
  EXPECT_NEAR(quad.state().velocity_mps.norm(), 0.0, 1e-3);
  EXPECT_NEAR(quad.state().yaw_rad, 1.0, 1e-6);
}

TEST(Quadrotor, RespectsSpeedAccelerationAndYawRateLimits) {
  VehicleParams limits;
  QuadrotorModel quad(limits);
  quad.reset({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Zero(), 0.0});
  const auto far = Setpoint::hover(Eigen::Vector3d(100, 0, 1), 3.0);
  const double dt = 0.005;  // the model's substep: one clamped acceleration per step
  QuadState prev = quad.state();
  double top_speed = 0.0;
  for (int k = 0; k < 2000; ++k) {
    quad.step(far, dt);
    const QuadState& s = quad.state();
    EXPECT_LE(s.velocity_mps.norm(), limits.max_speed_mps + 1e-9);
    EXPECT_LE((s.velocity_mps - prev.velocity_mps).norm() / dt, limits.max_accel_mps2 + 1e-6);
    EXPECT_LE(std::abs(geometry::wrapAngle(s.yaw_rad - prev.yaw_rad)) / dt,
              limits.max_yaw_rate_radps + 1e-6);
    top_speed = std::max(top_speed, s.velocity_mps.norm());
    prev = s;
  }
  EXPECT_NEAR(top_speed, limits.max_speed_mps, 1e-9);  // the limit is reached, not just respected
}

TEST(Quadrotor, TracksAMovingReference) {
  QuadrotorModel quad(VehicleParams{});
  quad.reset({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), 0.0});
  Setpoint sp;
  for (int k = 0; k <= 300; ++k) {  // reference moves at 1 m/s along x
    const double t = k / 30.0;
    sp.position_m = Eigen::Vector3d(t, 0, 1);
    sp.velocity_mps = Eigen::Vector3d(1, 0, 0);
    quad.step(sp, 1.0 / 30);
  }
  EXPECT_NEAR(quad.state().position_m.x(), sp.position_m.x(), 0.05);
  EXPECT_NEAR(quad.state().velocity_mps.x(), 1.0, 0.01);
}

TEST(Quadrotor, FloorStopsDescent) {
  QuadrotorModel quad(VehicleParams{});
  quad.reset({Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), 0.0});
  for (int k = 0; k < 100; ++k) quad.step(Setpoint::hover(Eigen::Vector3d(0, 0, -2), 0), 1.0 / 30);
  EXPECT_DOUBLE_EQ(quad.state().position_m.z(), 0.0);
  EXPECT_GE(quad.state().velocity_mps.z(), 0.0);
}

}  // namespace
}  // namespace sf::sim
