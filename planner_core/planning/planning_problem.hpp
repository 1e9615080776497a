#pragma once
// What one planning cycle is asked to solve, and the shared parameters.

#include "planner_core/geometry/box.hpp"
#include "planner_core/geometry/distance_map.hpp"
#include "planner_core/perception/predictor.hpp"

#include <Eigen/Core>

#include <array>
#include <vector>

namespace sf::planning {

/// Limits and clearances every stage of the planner shares.
struct VehicleLimits {
  double max_speed_mps =
      1.5;  ///< norm bound on the velocity control points (paper eq. 5: |v| <= v_max)
  double max_accel_mps2 = 3.0;    ///< norm bound on the acceleration control points
  double radius_m = 0.2;          ///< collision sphere
  double static_margin_m = 0.15;  ///< clearance to walls beyond the radius
  double min_altitude_m = 0.4;
  double max_altitude_m = 2.5;
};

/// A moving obstacle as the planner sees it: for each trajectory segment j (time
/// [t0 + j dt, t0 + (j+1) dt]), the prism the person may occupy, already grown
/// by the UAV's radius and margin. A hull with an empty footprint constrains
/// nothing.
struct MovingObstacle {
  int track_id = 0;
  std::vector<perception::PredictedHull> segment_hulls;
};

struct PlanningProblem {
  double start_time_s = 0.0;
  std::array<Eigen::Vector3d, 3>
      start_control_points;  ///< fix position, velocity and acceleration at the start
  Eigen::Vector3d goal_m = Eigen::Vector3d::Zero();  ///< the curve ends at rest here
  const geometry::DistanceMap* map = nullptr;        ///< static obstacles (required)
  std::vector<MovingObstacle> obstacles;
  geometry::Aabb bounds;  ///< the geofence: every control point stays inside
};

}  // namespace sf::planning
