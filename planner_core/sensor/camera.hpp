#pragma once
// Pinhole camera intrinsics. Pixel (u, v) has its centre at integer coordinates;
// u grows to the right, v grows downwards.

#include <Eigen/Core>

#include <cmath>

namespace sf::sensor {

struct PinholeIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 0.0;  ///< focal length, pixels
  double fy = 0.0;
  double cx = 0.0;  ///< principal point, pixels
  double cy = 0.0;

  /// Intrinsics of a camera with the given full horizontal and vertical fields of
  /// view (radians) and the principal point at the image centre.
  static PinholeIntrinsics fromFov(int width, int height, double hfov_rad, double vfov_rad) {
    PinholeIntrinsics k;
    k.width = width;
    k.height = height;
    k.fx = 0.5 * width / std::tan(0.5 * hfov_rad);
    k.fy = 0.5 * height / std::tan(0.5 * vfov_rad);
    k.cx = 0.5 * (width - 1);
    k.cy = 0.5 * (height - 1);
    return k;
  }

  /// Point in the camera frame seen at pixel (u, v) with depth z (metres).
  Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) / fx * z, (v - cy) / fy * z, z};
  }
  /// Pixel coordinates of a camera-frame point with z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
};

}  // namespace sf::sensor
