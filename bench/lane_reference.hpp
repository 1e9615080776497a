#pragma once
// A scripted reference for the UAV: constant speed along a polyline, facing +x.
// Used where a flight is needed before (or without) the planner.

#include "sim/quadrotor.hpp"

#include <Eigen/Core>

#include <vector>

namespace sf::bench {

class LaneReference {
 public:
  LaneReference(std::vector<Eigen::Vector3d> points, double speed)
      : points_(std::move(points)), speed_(speed) {}

  /// start -> `offset_m` to the right of the start-goal line -> goal, at `speed`.
  static LaneReference sideLane(const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                                double offset_m, double speed) {
    return LaneReference({start, start + Eigen::Vector3d(2.5, -offset_m, 0),
                          goal + Eigen::Vector3d(-2.5, -offset_m, 0), goal},
                         speed);
  }

  sim::Setpoint at(double t) const {
    double s = speed_ * t;
    for (std::size_t i = 0; i + 1 < points_.size(); ++i) {
      const Eigen::Vector3d d = points_[i + 1] - points_[i];
      const double len = d.norm();
      if (s <= len)
        return {points_[i] + d * (s / len), d / len * speed_, Eigen::Vector3d::Zero(), 0.0};
      s -= len;
    }
    return sim::Setpoint::hover(points_.back(), 0.0);
  }
  double duration() const {
    double len = 0;
    for (std::size_t i = 0; i + 1 < points_.size(); ++i)
      len += (points_[i + 1] - points_[i]).norm();
    return len / speed_;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  double speed_;
};

}  // namespace sf::bench
