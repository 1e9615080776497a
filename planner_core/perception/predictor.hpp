#pragma once
// Short-term prediction of moving people (paper §3.2, after Eppenberger et al.):
// the Kalman filter's constant-velocity extrapolation with its covariance
// propagated in time, so the uncertainty grows with the horizon. For the
// planner, the space a person may occupy during a time interval is a convex
// prism: the hull of the uncertainty discs at the interval's ends (the radius is
// a convex function of time, so the discs in between lie inside it), extruded
// from the floor to the top of the body.

#include "planner_core/geometry/convex_hull.hpp"
#include "planner_core/perception/tracker.hpp"

#include <Eigen/Core>

#include <vector>

namespace sf::perception {

struct PredictionParams {
  double walker_accel_sigma_mps2 = 0.1;  ///< unmodelled acceleration of a walker over the horizon
  double sigma_scale = 1.5;              ///< hull radius covers this many standard deviations
  double max_sigma_m = 0.5;              ///< cap on the uncertainty part of the radius
  double extra_margin_m = 0.05;          ///< added to the body's half-width
  int disc_vertices = 8;                 ///< polygon approximating each disc (circumscribed)
};

/// Space a person may occupy during [t0_s, t1_s].
struct PredictedHull {
  double t0_s = 0.0, t1_s = 0.0;
  geometry::Polygon2 footprint;  ///< convex, counter-clockwise, world xy
  double z_min_m = 0.0, z_max_m = 0.0;

  /// The prism's corners (footprint at z_min, then at z_max): the O of paper eq. 5.
  std::vector<Eigen::Vector3d> vertices() const;
};

struct PredictedPosition {
  double t_s = 0.0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double sigma_m = 0.0;  ///< largest standard deviation of the position, m
};

class Predictor {
 public:
  explicit Predictor(const PredictionParams& params = {}) : params_(params) {}

  /// Mean and uncertainty of the track's position at time t (t >= its last update).
  PredictedPosition at(const Track& track, double t_s) const;
  /// Positions at t_now + k * step for k = 1..steps.
  std::vector<PredictedPosition> path(const Track& track, double t_now_s, double step_s,
                                      int steps) const;
  /// The prism the person may occupy during [t0, t1].
  PredictedHull hull(const Track& track, double t0_s, double t1_s) const;
  /// Radius of the disc at time t: body half-width, margin, and scaled sigma.
  double radius(const Track& track, double t_s) const;

  const PredictionParams& params() const { return params_; }

 private:
  PredictionParams params_;
};

}  // namespace sf::perception
