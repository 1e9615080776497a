#pragma once
// Poses and frame conventions.
//
// World frame: x forward along the scenario's main axis, y left, z up (metres).
// Camera frame (optical): x right, y down, z along the viewing direction.
// A transform named T_a_b maps coordinates in frame b to frame a.

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

namespace sf::geometry {

constexpr double deg2rad(double deg) {
  return deg * std::numbers::pi / 180.0;
}
constexpr double rad2deg(double rad) {
  return rad * 180.0 / std::numbers::pi;
}

/// Wraps an angle to (-pi, pi].
inline double wrapAngle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a <= 0.0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

/// Pose of a forward-looking camera at `p_world` whose optical axis is the
/// horizontal heading `yaw_rad` (no pitch, no roll).
inline Eigen::Isometry3d forwardCameraPose(const Eigen::Vector3d& p_world, double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Eigen::Matrix3d R_world_camera;
  // columns: camera x (right), camera y (down), camera z (forward), in world.
  R_world_camera.col(0) = Eigen::Vector3d(s, -c, 0.0);
  R_world_camera.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);
  R_world_camera.col(2) = Eigen::Vector3d(c, s, 0.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_world_camera;
  T.translation() = p_world;
  return T;
}

}  // namespace sf::geometry
