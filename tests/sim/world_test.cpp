#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::sim {
namespace {

// The corridor with every body fixed at 0.5 x 0.3 x 1.75 m (unless `drawn`), so
// that distances can be written down.
Scenario corridor(bool drawn = false) {
  Scenario s = loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
  if (!drawn) s.body = BodyParams{0.5, 0.3, 1.75};
  return s;
}

QuadState at(double x, double y, double z, double yaw = 0.0) {
  return {Eigen::Vector3d(x, y, z), Eigen::Vector3d::Zero(), yaw};
}

TEST(World, ClearanceToPersonAndWalls) {
  World w(corridor(), 1);
  w.setTime(
      0.0);  // the walker stands at x = 12, facing -x: body x in [11.85, 12.15], y in [-0.25, 0.25]
  w.setUav(at(10.0, 0.0, 1.0));
  Clearance c = w.clearance();
  EXPECT_NEAR(c.to_people_m, 11.85 - 10.0 - 0.2, 1e-9);
  EXPECT_NEAR(c.to_static_m, 2.0 - 0.2, 1e-9);  // both side walls at |y| = 2
  EXPECT_EQ(c.nearest_person, 0);
  EXPECT_FALSE(c.collision());

  w.setUav(at(12.0, 0.4, 1.0));  // 0.15 m beside the body: the 0.2 m sphere touches it
  c = w.clearance();
  EXPECT_NEAR(c.to_people_m, 0.15 - 0.2, 1e-9);
  EXPECT_TRUE(c.collision());

  w.setUav(at(12.0, 0.0, 1.9));  // above the head (1.75 m) by 0.15 m
  EXPECT_TRUE(w.clearance().collision());
  w.setUav(at(12.0, 0.0, 2.0));  // 0.25 m above: clear
  EXPECT_FALSE(w.clearance().collision());

  w.setUav(at(5.0, 1.85, 1.0));  // 0.15 m from the north wall
  c = w.clearance();
  EXPECT_NEAR(c.to_static_m, -0.05, 1e-9);
  EXPECT_TRUE(c.collision());
}

TEST(World, PeopleMoveWithTime) {
  World w(corridor(), 1);
  Setpoint hold = Setpoint::hover(w.uav().position_m, 0.0);
  for (int k = 0; k < 90; ++k) w.step(hold, 1.0 / 30);  // 3 s
  EXPECT_NEAR(w.time(), 3.0, 1e-9);
  EXPECT_NEAR(w.people()[0].position_m.x(), 9.0, 1e-6);
  EXPECT_NEAR(w.people()[0].velocity_mps.x(), -1.0, 1e-12);
}

TEST(World, FramesSeeThePersonWhereTheyAre) {
  World w(corridor(), 1);
  w.setTime(7.0);  // walker at x = 5, 4.5 m in front of the UAV
  const CameraCapture cap = w.captureFrame();
  const std::uint16_t id = w.personObjectId(0);
  EXPECT_EQ(w.objects()[id].cls, ObjectClass::kPerson);
  // The centre pixel looks straight at the body's near face (x = 4.85).
  const int u = cap.frame.intrinsics.width / 2, v = cap.frame.intrinsics.height / 2;
  EXPECT_EQ(cap.object_id.at(u, v), id);
  int near_person = 0, person_pixels = 0;
  for (int dv = -5; dv <= 5; ++dv)
    for (int du = -5; du <= 5; ++du) {
      const auto mm = cap.frame.depth_mm.at(u + du, v + dv);
      if (mm == 0) continue;
      ++person_pixels;
      near_person += std::abs(mm / 1000.0 - (4.85 - 0.5)) < 4 * 0.0042 * 4.35 * 4.35;
    }
  EXPECT_GE(near_person, person_pixels - 1);
  EXPECT_GT(person_pixels, 100);
}

TEST(World, FramesCarryTheOdometrysPoseWithTheConfiguredWhiteNoise) {
  World w(corridor(), 3);
  const PoseNoiseParams& n = w.scenario().pose_noise;
  double pos2 = 0, yaw2 = 0, vel2 = 0;
  const int frames = 1000;
  CameraCapture cap;
  const Setpoint sp = Setpoint::hover(w.uav().position_m + Eigen::Vector3d(0.5, 0, 0), 0.0);
  for (int k = 0; k < frames; ++k) {
    w.step(sp, 1.0 / 30);
    w.captureFrame(cap);
    // Against the odometry frame (which drifts), the reading is white noise.
    const QuadState clean = w.odometry().toOdometry(w.uav());
    pos2 += (cap.estimate.position_m - clean.position_m).squaredNorm();
    yaw2 += std::pow(cap.estimate.yaw_rad - clean.yaw_rad, 2);
    const QuadState between = w.estimatedState();
    vel2 += (between.velocity_mps - clean.velocity_mps).squaredNorm();
    // The frame's pose is the estimate's: position and heading.
    EXPECT_TRUE(cap.frame.T_world_camera.translation().isApprox(cap.estimate.position_m, 1e-12));
    const Eigen::Vector3d forward = cap.frame.T_world_camera.linear().col(2);
    EXPECT_NEAR(std::atan2(forward.y(), forward.x()), cap.estimate.yaw_rad, 1e-9);
  }
  // Standard errors of a sigma from 3,000 (1,000) samples: 1.3 % (2.2 %).
  EXPECT_NEAR(std::sqrt(pos2 / (3.0 * frames)), n.position_sigma_m, 0.06 * n.position_sigma_m);
  EXPECT_NEAR(std::sqrt(vel2 / (3.0 * frames)), n.velocity_sigma_mps, 0.06 * n.velocity_sigma_mps);
  EXPECT_NEAR(std::sqrt(yaw2 / frames), n.yaw_sigma_rad, 0.1 * n.yaw_sigma_rad);
  // And the odometry frame has moved off the world.
  EXPECT_GT(w.odometry().positionDrift().norm(), 0.0);
  EXPECT_NE(w.odometry().yawDrift(), 0.0);
}

TEST(World, SameSeedSameFramesDifferentSeedDifferentNoise) {
  World a(corridor(), 11), b(corridor(), 11), c(corridor(), 12);
  const Setpoint sp = Setpoint::hover(Eigen::Vector3d(6, 0.5, 1.4), 0.3);
  for (int k = 0; k < 20; ++k) {
    a.step(sp, 1.0 / 30);
    b.step(sp, 1.0 / 30);
    c.step(sp, 1.0 / 30);
  }
  const CameraCapture fa = a.captureFrame(), fb = b.captureFrame(), fc = c.captureFrame();
  EXPECT_EQ(fa.frame.depth_mm.data, fb.frame.depth_mm.data);
  EXPECT_EQ(fa.frame.rgb.data, fb.frame.rgb.data);
  EXPECT_EQ(fa.object_id.data, fb.object_id.data);
  EXPECT_TRUE(fa.frame.T_world_camera.isApprox(fb.frame.T_world_camera, 0.0));
  EXPECT_EQ(a.uav().position_m, b.uav().position_m);
  EXPECT_NE(fa.frame.depth_mm.data, fc.frame.depth_mm.data);
  EXPECT_EQ(fa.object_id.data, fc.object_id.data);  // with bodies fixed, the world does not
                                                    // depend on the seed
  World d(corridor(/*drawn=*/true), 11), e(corridor(true), 12);
  EXPECT_NE(d.people()[0].body.width_m, e.people()[0].body.width_m);  // drawn bodies do
}

}  // namespace
}  // namespace sf::sim
