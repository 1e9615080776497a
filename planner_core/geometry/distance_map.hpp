#pragma once
// The narrow interface through which the planner asks about static obstacles.
// The local voxel map implements it; tests use fake maps.

#include <Eigen/Core>

namespace sf::geometry {

class DistanceMap {
 public:
  virtual ~DistanceMap() = default;
  /// Distance from p to the nearest static obstacle (saturating), metres; the
  /// gradient with respect to p when `gradient` is not null.
  virtual double distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient = nullptr) const = 0;
  virtual bool isOccupied(const Eigen::Vector3d& p) const = 0;
};

}  // namespace sf::geometry
