#pragma once
// Control-point A* search (paper §3.3, eq. 3, after Tang et al.'s BNUK search):
// nodes are B-spline control points. From the last one, a new control point is
// placed by choosing an acceleration control point from a small set, which
// keeps velocity and acceleration feasible on the control points by
// construction; each new segment's convex hull is checked against the static
// map and against the moving obstacles' prisms over the segment's interval.
// F = g + lambda h, g the time and smoothness (squared acceleration) so far, h
// the time to the goal at full speed. The curve starts on the three given
// control points and ends with three control points at the goal, reached from
// a node by a short smooth ending (a "one-shot" connection) once it is near.

#include "planner_core/util/wall_clock.hpp"

#include "planner_core/planning/planning_problem.hpp"

#include <string>
#include <vector>

namespace sf::planning {

struct SearchParams {
  double knot_interval_s = 0.25;  ///< dt of the uniform B-spline
  int accel_directions = 8;  ///< horizontal acceleration control points: this many headings ...
  int accel_magnitudes = 2;  ///< ... times this many magnitudes (k / n * a_max), plus zero
  int vertical_levels = 0;   ///< vertical accelerations {-n..n}/n * a_max / 2 (0: hold altitude)
  double heuristic_weight = 2.0;       ///< lambda
  double accel_weight = 0.02;          ///< s^2/m^2 per (m/s^2)^2 of acceleration, per second
  double position_resolution_m = 0.2;  ///< closed-set cells
  double velocity_resolution_mps = 0.4;
  double finish_radius_m = 2.5;  ///< within this of the goal, try to end the curve there
  int max_finish_points = 8;     ///< control points the ending may insert before the goal
  int max_expansions =
      2500;  ///< the budget; deterministic, so a seed gives the same flight anywhere
  double max_time_s = 0.25 * util::kWallClockScale;  ///< wall-clock safety net only (a slow machine
                                                     ///< must not change results)
  int max_segments = 60;
  /// The share of the vehicle's top speed it flies at (a speed asked for, a
  /// cap), in (0, 1]: the accelerations tried, the altitude law and the closed
  /// set's cells shrink with it, so that a slow search steps on the same grid,
  /// relative to its speed, as a fast one. Unscaled, at 0.5 m/s a knot's
  /// 0.125 m fell inside the 0.2 m cell just expanded (flying on was never
  /// pushed: the budget ran out every other cycle), and at 0.3 m/s or less
  /// every acceleration tried from rest was faster than allowed (no path).
  double speed_scale = 1.0;
};

enum class SearchStatus { kReachedGoal, kNoPath, kBudgetExhausted, kStartBlocked };
const char* to_string(SearchStatus s);

struct SearchResult {
  SearchStatus status = SearchStatus::kNoPath;
  std::vector<Eigen::Vector3d> control_points;  ///< the whole curve, start and goal points included
  int expansions = 0;
  /// Segments refused for a person's prism alone (the map let them through).
  /// None: the same search with smaller prisms would run exactly the same.
  int people_rejections = 0;
  /// The last segment index checked against people's prisms (-1: none). Prisms
  /// the same up to it: the same search too.
  int deepest_people_check = -1;
  double time_ms = 0.0;
  explicit operator bool() const { return status == SearchStatus::kReachedGoal; }
};

/// How far a goal may be for the search to reach it comfortably: its ending's
/// radius and 60 % of the ground its segments cover at full speed.
double searchReach(const SearchParams& params, const VehicleLimits& limits);

SearchResult searchControlPoints(const PlanningProblem& problem, const VehicleLimits& limits,
                                 const SearchParams& params = {});

/// Whether segment j (control points q[j..j+3]) is clear of the map and of every
/// obstacle's prism for that segment (shared by search, optimizer and replanner).
bool segmentIsSafe(const std::vector<Eigen::Vector3d>& q, int j, const PlanningProblem& problem,
                   const VehicleLimits& limits);

}  // namespace sf::planning
