#pragma once
// Distance maps with analytic answers for planner tests.

#include "planner_core/geometry/distance_map.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <vector>

namespace sf::planning::testing {

/// Vertical cylinders (pillars) of given radius, infinitely tall; distance saturates.
class PillarMap final : public geometry::DistanceMap {
 public:
  struct Pillar {
    Eigen::Vector2d c;
    double r;
  };
  explicit PillarMap(std::vector<Pillar> pillars, double saturation = 1.0)
      : pillars_(std::move(pillars)), sat_(saturation) {}
  double distance(const Eigen::Vector3d& p, Eigen::Vector3d* g) const override {
    double best = sat_;
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    for (const auto& pl : pillars_) {
      const Eigen::Vector2d d = p.head<2>() - pl.c;
      const double dist = std::max(0.0, d.norm() - pl.r);
      if (dist < best) {
        best = dist;
        grad = Eigen::Vector3d(d.x(), d.y(), 0) / std::max(1e-12, d.norm());
      }
    }
    if (g) *g = best < sat_ ? grad : Eigen::Vector3d::Zero();
    return best;
  }
  bool isOccupied(const Eigen::Vector3d& p) const override { return distance(p, nullptr) <= 0.0; }

 private:
  std::vector<Pillar> pillars_;
  double sat_;
};

/// A wall filling y >= y0 (everything on that side occupied); distance saturates.
class WallMap final : public geometry::DistanceMap {
 public:
  explicit WallMap(double y0, double saturation = 1.0) : y0_(y0), sat_(saturation) {}
  double distance(const Eigen::Vector3d& p, Eigen::Vector3d* g) const override {
    const double d = std::clamp(y0_ - p.y(), 0.0, sat_);
    if (g) *g = d < sat_ ? Eigen::Vector3d(0, -1, 0) : Eigen::Vector3d::Zero();
    return d;
  }
  bool isOccupied(const Eigen::Vector3d& p) const override { return p.y() >= y0_; }

 private:
  double y0_, sat_;
};

}  // namespace sf::planning::testing
