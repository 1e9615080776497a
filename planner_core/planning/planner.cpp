#include "planner_core/planning/planner.hpp"

namespace sf::planning {

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOptimized:
      return "optimized";
    case PlanStatus::kSearchOnly:
      return "search only";
    case PlanStatus::kNoPath:
      return "no path";
  }
  return "?";
}

PlanResult plan(const PlanningProblem& problem, const PlannerParams& params) {
  PlanResult r;
  const SearchResult found = searchControlPoints(problem, params.limits, params.search);
  r.info.search_status = found.status;
  r.info.expansions = found.expansions;
  r.info.people_rejections = found.people_rejections;
  r.info.deepest_people_check = found.deepest_people_check;
  r.info.search_ms = found.time_ms;
  if (!found) return r;
  const double dt = params.search.knot_interval_s;
  r.search_trajectory = geometry::UniformBspline(found.control_points, dt, problem.start_time_s);
  r.trajectory = r.search_trajectory;
  r.status = PlanStatus::kSearchOnly;
  if (!params.optimize) return r;
  const OptimizeResult opt =
      optimizeTrajectory(problem, params.limits, params.optimizer, found.control_points, dt);
  r.info.optimize_status = opt.status;
  r.info.evaluations = opt.evaluations;
  r.info.planes = opt.planes;
  r.info.optimize_ms = opt.time_ms;
  if (opt.status == OptimizeStatus::kConverged || opt.status == OptimizeStatus::kStoppedAtLimit) {
    r.trajectory = geometry::UniformBspline(opt.control_points, dt, problem.start_time_s);
    r.status = PlanStatus::kOptimized;
  }
  return r;
}

}  // namespace sf::planning
