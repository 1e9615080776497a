#pragma once
// One planning cycle: control-point search, then optimization (paper §3.3).

#include "planner_core/geometry/bspline.hpp"
#include "planner_core/planning/control_point_search.hpp"
#include "planner_core/planning/trajectory_optimizer.hpp"

namespace sf::planning {

struct PlannerParams {
  VehicleLimits limits;
  SearchParams search;
  OptimizerParams optimizer;
  bool optimize = true;  ///< false: fly the search's curve as it is
};

enum class PlanStatus {
  kOptimized,   ///< searched and optimized
  kSearchOnly,  ///< the optimizer's result was not better or not safe: the searched curve
  kNoPath,      ///< no safe curve to the goal within the budget
};
const char* to_string(PlanStatus s);

struct PlanInfo {
  SearchStatus search_status = SearchStatus::kNoPath;
  OptimizeStatus optimize_status = OptimizeStatus::kFailed;
  int expansions = 0;
  int people_rejections = 0;      ///< the search's segments refused for a person alone
  int deepest_people_check = -1;  ///< the last segment it checked against people
  int evaluations = 0;
  int planes = 0;
  double search_ms = 0.0, optimize_ms = 0.0;
  double total_ms() const { return search_ms + optimize_ms; }
};

struct PlanResult {
  PlanStatus status = PlanStatus::kNoPath;
  geometry::UniformBspline trajectory;  ///< what to fly (empty when kNoPath)
  geometry::UniformBspline
      search_trajectory;  ///< the search's curve, for drawing (paper Fig. 4, blue)
  PlanInfo info;
  explicit operator bool() const { return status != PlanStatus::kNoPath; }
};

PlanResult plan(const PlanningProblem& problem, const PlannerParams& params);

}  // namespace sf::planning
