#pragma once
// A pedestrian walking its path at constant speed: position, velocity and body
// box as closed-form functions of time.

#include "planner_core/geometry/box.hpp"
#include "sim/scenario.hpp"

#include <Eigen/Core>

#include <vector>

namespace sf::sim {

struct PersonState {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  ///< centre of the footprint
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;  ///< walking direction
  geometry::YawBox body;
};

class PedestrianPath {
 public:
  PedestrianPath(const PersonSpec& spec, const BodyParams& body);

  /// State at simulated time t (seconds; any real t, the motion is periodic).
  PersonState at(double t_s) const;
  /// Length of one full cycle, metres (there and back for back-and-forth).
  double cycleLength() const { return cycle_m_; }
  /// Duration of one full cycle, pauses included (0 for a person standing still).
  double cycleTime() const;

 private:
  /// Arc length along the cycle's polyline at time t; `standing` when pausing.
  double arcLengthAt(double t_s, bool* standing) const;

  PersonSpec spec_;
  BodyParams body_;
  std::vector<Eigen::Vector2d> points_;  ///< the polyline walked in one cycle
  std::vector<double> cumulative_m_;     ///< arc length at each point
  double cycle_m_ = 0.0;
};

}  // namespace sf::sim
