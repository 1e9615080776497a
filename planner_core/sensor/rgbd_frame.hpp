#pragma once
// One synchronized RGB-D frame with the camera pose, as a drone (or the
// simulator) delivers it to perception. Nothing here says where it came from.

#include "planner_core/sensor/camera.hpp"
#include "planner_core/sensor/image.hpp"

#include <Eigen/Geometry>

#include <cstdint>

namespace sf::sensor {

struct RgbdFrame {
  std::int64_t sequence = 0;  ///< frame counter, increasing
  double stamp_s = 0.0;       ///< capture time
  PinholeIntrinsics intrinsics;
  double min_range_m = 0.2;  ///< depth outside [min, max] range is reported as 0
  double max_range_m = 6.0;
  DepthImageMm depth_mm;  ///< registered to the RGB image, same size
  RgbImage rgb;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();  ///< as estimated (noisy)
};

}  // namespace sf::sensor
