#pragma once
// Boxes: axis-aligned (walls, pillars) and yaw-rotated (people), with exact
// point-to-box distances used for ground-truth clearance and collision checks.

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>

namespace sf::geometry {

/// Axis-aligned box in the world frame, metres. Invariant: min <= max per axis.
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();

  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d size() const { return max - min; }
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

/// Euclidean distance from p to the box (0 when p is inside or on it).
inline double distance(const Aabb& box, const Eigen::Vector3d& p) {
  const Eigen::Vector3d below = (box.min - p).cwiseMax(0.0);
  const Eigen::Vector3d above = (p - box.max).cwiseMax(0.0);
  return (below + above).norm();
}

/// A box standing on a horizontal base, rotated about the vertical axis.
/// `center_xy` is the centre of its footprint; `yaw_rad` turns its local x axis
/// (the `length_m` side) away from the world x axis.
struct YawBox {
  Eigen::Vector2d center_xy = Eigen::Vector2d::Zero();
  double yaw_rad = 0.0;
  double length_m = 0.0;  ///< extent along local x
  double width_m = 0.0;   ///< extent along local y
  double z_min_m = 0.0;
  double z_max_m = 0.0;

  /// The 8 corners; bottom four first, counter-clockwise seen from above.
  std::array<Eigen::Vector3d, 8> corners() const {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    const Eigen::Vector2d ax(c * 0.5 * length_m, s * 0.5 * length_m);
    const Eigen::Vector2d ay(-s * 0.5 * width_m, c * 0.5 * width_m);
    const std::array<Eigen::Vector2d, 4> xy = {center_xy - ax - ay, center_xy + ax - ay,
                                               center_xy + ax + ay, center_xy - ax + ay};
    std::array<Eigen::Vector3d, 8> out;
    for (int i = 0; i < 4; ++i) {
      out[i] = Eigen::Vector3d(xy[i].x(), xy[i].y(), z_min_m);
      out[i + 4] = Eigen::Vector3d(xy[i].x(), xy[i].y(), z_max_m);
    }
    return out;
  }
};

/// Euclidean distance from p to the yaw-rotated box (0 inside).
inline double distance(const YawBox& box, const Eigen::Vector3d& p) {
  const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
  const Eigen::Vector2d d = p.head<2>() - box.center_xy;
  const double lx = c * d.x() + s * d.y();
  const double ly = -s * d.x() + c * d.y();
  const double ex = std::max(std::abs(lx) - 0.5 * box.length_m, 0.0);
  const double ey = std::max(std::abs(ly) - 0.5 * box.width_m, 0.0);
  const double ez = std::max({box.z_min_m - p.z(), p.z() - box.z_max_m, 0.0});
  return std::sqrt(ex * ex + ey * ey + ez * ez);
}

}  // namespace sf::geometry
