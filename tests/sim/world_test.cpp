#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sf::sim {
namespace {

Scenario corridor() {
  return loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/corridor.json");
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

TEST(World, PoseNoiseHasTheConfiguredSigma) {
  World w(corridor(), 3);
  double sum2 = 0;
  const int n = 1000;
  CameraCapture cap;
  for (int k = 0; k < n; ++k) {
    w.captureFrame(cap);
    const Eigen::Vector3d e =
        cap.frame.T_world_camera.translation() - cap.T_world_camera_true.translation();
    sum2 += e.squaredNorm();
    EXPECT_TRUE(cap.frame.T_world_camera.linear().isApprox(cap.T_world_camera_true.linear()));
  }
  const double sigma = std::sqrt(sum2 / (3.0 * n));
  EXPECT_NEAR(sigma, 0.01, 0.01 * 0.06);  // se of sigma is 1.3 % here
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
  EXPECT_EQ(fa.object_id.data, fc.object_id.data);  // the world itself does not depend on the seed
}

}  // namespace
}  // namespace sf::sim
