#pragma once
// What the page draws, as JSON: the autopilot's curves, the people's predicted
// prisms and the static map's occupied cells. Shared by the server's telemetry
// and `safeflight fly --record`, so that live view and replay read the same
// shapes (docs/api.md, "Drawing").

#include "planner_core/autopilot/autopilot.hpp"

#include <nlohmann/json.hpp>

namespace sf::server {

/// {start_s, knot_interval_s, control_points: [[x, y, z], ...]}: a uniform cubic
/// B-spline the page evaluates itself; null when empty.
nlohmann::json curveJson(const geometry::UniformBspline& curve);

/// [{track_id, hulls: [{t0_s, t1_s, footprint: [[x, y], ...]}]}] of the last plan.
nlohmann::json predictionsJson(const std::vector<planning::MovingObstacle>& obstacles);

/// [[x, y], ...] and [[x, y, z], ...]: a route, the cells of possible unseen
/// people, the way out (millimetres).
nlohmann::json pointsJson(const std::vector<Eigen::Vector2d>& points);
nlohmann::json pointsJson(const std::vector<Eigen::Vector3d>& points);

/// The local map's occupied voxels between z_min and z_max, as distinct xy cells:
/// {resolution_m, window: {min, max}, cells: [[x, y], ...]} (cell centres).
nlohmann::json occupiedCellsJson(const perception::LocalMap& map, double z_min_m = 0.3,
                                 double z_max_m = 2.5);

}  // namespace sf::server
