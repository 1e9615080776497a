#pragma once
// Trajectory optimization (paper §3.3, eqs. 4-5) with NLopt: the augmented
// Lagrangian method (AUGLAG) around low-storage BFGS (LD_LBFGS).
//
// Variables: the free control points (all but the three at the start and the
// three at the goal) and one separating plane (n, d) per segment and moving
// obstacle close to it. Cost: smoothness (squared jerk control points) plus a
// collision cost from the distance field at the control points. Constraints:
// n.O + d >= 1 for the obstacle prism's vertices, n.Q + d <= -1 for the
// segment's control points, |V| <= v_max and |A| <= a_max (Euclidean norm, as
// the vehicle's limits are) on the velocity and acceleration control points. Gradients are
// analytic.

#include "planner_core/util/wall_clock.hpp"

#include "planner_core/planning/planning_problem.hpp"

#include <string>
#include <vector>

namespace sf::planning {

struct OptimizerParams {
  double smoothness_weight = 1.0;  ///< on sum |J_i|^2 dt (jerk control points)
  double collision_weight = 20.0;  ///< on sum (d_safe - d)^2 over control points closer than d_safe
  double collision_distance_m = 0.5;  ///< d_safe: wanted distance from the control points to walls
  double pair_distance_m = 1.5;  ///< only segments within this of an obstacle prism get a plane
  int max_evaluations = 300;     ///< the budget; deterministic
  double max_time_s = 0.25 * util::kWallClockScale;  ///< wall-clock safety net only
  double constraint_tolerance = 1e-3;
};

enum class OptimizeStatus { kConverged, kStoppedAtLimit, kInfeasible, kFailed };
const char* to_string(OptimizeStatus s);

struct OptimizeResult {
  OptimizeStatus status = OptimizeStatus::kFailed;
  std::vector<Eigen::Vector3d> control_points;  ///< optimized (or the input when failed)
  int evaluations = 0;
  int planes = 0;
  double cost_before = 0.0, cost_after = 0.0;
  double max_violation = 0.0;  ///< largest constraint value at the end (<= tolerance when feasible)
  double time_ms = 0.0;
  std::string nlopt_result;
};

/// The objective and constraints of the problem, for tests (finite-difference
/// checks) and for the optimizer itself. x packs the free control points then
/// the planes (n, d).
class TrajectoryObjective {
 public:
  TrajectoryObjective(const PlanningProblem& problem, const VehicleLimits& limits,
                      const OptimizerParams& params, std::vector<Eigen::Vector3d> initial,
                      double knot_interval_s);

  int dimension() const { return static_cast<int>(x0_.size()); }
  int constraints() const;
  const std::vector<double>& initialGuess() const { return x0_; }
  int planes() const { return static_cast<int>(pairs_.size()); }

  double cost(const std::vector<double>& x, std::vector<double>* grad) const;
  /// c_k(x) <= 0 for every k; jacobian row-major (constraints x dimension) if not null.
  void evaluateConstraints(const std::vector<double>& x, std::vector<double>& c,
                           std::vector<double>* jacobian) const;
  /// The same into the optimizer's own arrays (constraints() values, and
  /// constraints() x dimension() for the jacobian), copying neither.
  void evaluateConstraints(const double* x, double* c, double* jacobian) const;
  std::vector<Eigen::Vector3d> controlPoints(const std::vector<double>& x) const;
  std::vector<Eigen::Vector3d> controlPoints(const double* x) const;

 private:
  struct Pair {
    int segment, obstacle;
  };
  const PlanningProblem& problem_;
  VehicleLimits limits_;
  OptimizerParams params_;
  std::vector<Eigen::Vector3d> q_;  ///< all control points; the fixed ones are read from here
  double dt_;
  int first_free_ = 3, free_count_ = 0;
  std::vector<Pair> pairs_;
  std::vector<double> x0_;
};

OptimizeResult optimizeTrajectory(const PlanningProblem& problem, const VehicleLimits& limits,
                                  const OptimizerParams& params,
                                  const std::vector<Eigen::Vector3d>& initial,
                                  double knot_interval_s);

}  // namespace sf::planning
