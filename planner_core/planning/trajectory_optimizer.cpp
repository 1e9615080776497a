#include "planner_core/planning/trajectory_optimizer.hpp"

#include "planner_core/planning/control_point_search.hpp"
#include "planner_core/planning/segment_checks.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace sf::planning {

const char* to_string(OptimizeStatus s) {
  switch (s) {
    case OptimizeStatus::kConverged:
      return "converged";
    case OptimizeStatus::kStoppedAtLimit:
      return "stopped at its limit";
    case OptimizeStatus::kInfeasible:
      return "infeasible";
    case OptimizeStatus::kFailed:
      return "failed";
  }
  return "?";
}

namespace {
constexpr double kJerkCoeff[4] = {-1.0, 3.0, -3.0,
                                  1.0};  // third difference Q_{i+3} - 3 Q_{i+2} + 3 Q_{i+1} - Q_i
}

TrajectoryObjective::TrajectoryObjective(const PlanningProblem& problem,
                                         const VehicleLimits& limits, const OptimizerParams& params,
                                         std::vector<Eigen::Vector3d> initial,
                                         double knot_interval_s)
    : problem_(problem),
      limits_(limits),
      params_(params),
      q_(std::move(initial)),
      dt_(knot_interval_s) {
  free_count_ = std::max(0, static_cast<int>(q_.size()) - 6);
  for (int i = 0; i < free_count_; ++i)
    for (int a = 0; a < 3; ++a) x0_.push_back(q_[static_cast<std::size_t>(first_free_ + i)][a]);
  // A plane for each segment that passes near an obstacle's prism, initialized to
  // the plane separating them now.
  const int segments = static_cast<int>(q_.size()) - 3;
  for (int o = 0; o < static_cast<int>(problem.obstacles.size()); ++o) {
    const auto& hulls = problem.obstacles[static_cast<std::size_t>(o)].segment_hulls;
    for (int j = 0; j < segments && j < static_cast<int>(hulls.size()); ++j) {
      const Eigen::Vector3d* seg = q_.data() + j;
      const auto& hull = hulls[static_cast<std::size_t>(j)];
      if (hull.footprint.empty()) continue;  // no constraint for this segment
      const geometry::Polygon2 a = geometry::convexHull(
          {seg[0].head<2>(), seg[1].head<2>(), seg[2].head<2>(), seg[3].head<2>()});
      if (geometry::separatingAxis(a, hull.footprint).gap() > params.pair_distance_m) continue;
      const auto plane = separateFromObstacle(seg, hull);
      if (!plane) continue;  // overlapping now: the search would not have produced this
      pairs_.push_back({j, o});
      for (int k = 0; k < 3; ++k) x0_.push_back(plane->n[k]);
      x0_.push_back(plane->d);
    }
  }
}

std::vector<Eigen::Vector3d> TrajectoryObjective::controlPoints(
    const std::vector<double>& x) const {
  return controlPoints(x.data());
}

std::vector<Eigen::Vector3d> TrajectoryObjective::controlPoints(const double* x) const {
  std::vector<Eigen::Vector3d> q = q_;
  for (int i = 0; i < free_count_; ++i)
    q[static_cast<std::size_t>(first_free_ + i)] =
        Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
  return q;
}

double TrajectoryObjective::cost(const std::vector<double>& x, std::vector<double>* grad) const {
  const std::vector<Eigen::Vector3d> q = controlPoints(x);
  if (grad) grad->assign(x.size(), 0.0);
  auto freeIndex = [&](int i) {
    return i >= first_free_ && i < first_free_ + free_count_ ? i - first_free_ : -1;
  };
  double f = 0.0;
  // Smoothness: squared third differences (jerk * dt^3).
  for (int i = 0; i + 3 < static_cast<int>(q.size()); ++i) {
    Eigen::Vector3d j = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) j += kJerkCoeff[k] * q[static_cast<std::size_t>(i + k)];
    f += params_.smoothness_weight * j.squaredNorm();
    if (!grad) continue;
    for (int k = 0; k < 4; ++k) {
      const int fi = freeIndex(i + k);
      if (fi < 0) continue;
      for (int a = 0; a < 3; ++a)
        (*grad)[static_cast<std::size_t>(3 * fi + a)] +=
            params_.smoothness_weight * 2.0 * j[a] * kJerkCoeff[k];
    }
  }
  // Collision: control points closer to the walls than d_safe.
  for (int fi = 0; fi < free_count_; ++fi) {
    Eigen::Vector3d g;
    const double d = problem_.map->distance(q[static_cast<std::size_t>(first_free_ + fi)], &g);
    if (d >= params_.collision_distance_m) continue;
    const double e = params_.collision_distance_m - d;
    f += params_.collision_weight * e * e;
    if (grad)
      for (int a = 0; a < 3; ++a)
        (*grad)[static_cast<std::size_t>(3 * fi + a)] += -2.0 * params_.collision_weight * e * g[a];
  }
  return f;
}

int TrajectoryObjective::constraints() const {
  int m = 0;
  for (const Pair& p : pairs_)
    m += static_cast<int>(problem_.obstacles[static_cast<std::size_t>(p.obstacle)]
                              .segment_hulls[static_cast<std::size_t>(p.segment)]
                              .vertices()
                              .size()) +
         4;
  if (free_count_ > 0) m += (free_count_ + 1) + (free_count_ + 2);
  return m;
}

void TrajectoryObjective::evaluateConstraints(const std::vector<double>& x, std::vector<double>& c,
                                              std::vector<double>* jac) const {
  c.assign(static_cast<std::size_t>(constraints()), 0.0);
  if (jac) jac->assign(c.size() * x.size(), 0.0);
  evaluateConstraints(x.data(), c.data(), jac ? jac->data() : nullptr);
}

void TrajectoryObjective::evaluateConstraints(const double* x, double* c, double* jac) const {
  const std::vector<Eigen::Vector3d> q = controlPoints(x);
  const std::size_t n = x0_.size(), m = static_cast<std::size_t>(constraints());
  std::fill(c, c + m, 0.0);
  if (jac) std::fill(jac, jac + m * n, 0.0);
  auto freeIndex = [&](int i) {
    return i >= first_free_ && i < first_free_ + free_count_ ? i - first_free_ : -1;
  };
  std::size_t row = 0;
  auto J = [&](std::size_t r, std::size_t col) -> double& { return jac[r * n + col]; };
  // Separating planes.
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const std::size_t base = static_cast<std::size_t>(3 * free_count_) + 4 * p;
    const Eigen::Vector3d nv(x[base], x[base + 1], x[base + 2]);
    const double d = x[base + 3];
    const auto verts = problem_.obstacles[static_cast<std::size_t>(pairs_[p].obstacle)]
                           .segment_hulls[static_cast<std::size_t>(pairs_[p].segment)]
                           .vertices();
    for (const auto& o : verts) {  // 1 - (n.O + d) <= 0
      c[row] = 1.0 - (nv.dot(o) + d);
      if (jac) {
        for (int a = 0; a < 3; ++a) J(row, base + static_cast<std::size_t>(a)) = -o[a];
        J(row, base + 3) = -1.0;
      }
      ++row;
    }
    for (int k = 0; k < 4; ++k) {  // n.Q + d + 1 <= 0
      const int i = pairs_[p].segment + k;
      const Eigen::Vector3d& qi = q[static_cast<std::size_t>(i)];
      c[row] = nv.dot(qi) + d + 1.0;
      if (jac) {
        for (int a = 0; a < 3; ++a) J(row, base + static_cast<std::size_t>(a)) = qi[a];
        J(row, base + 3) = 1.0;
        if (const int fi = freeIndex(i); fi >= 0)
          for (int a = 0; a < 3; ++a) J(row, static_cast<std::size_t>(3 * fi + a)) = nv[a];
      }
      ++row;
    }
  }
  if (free_count_ == 0) return;
  // |V_i|^2 <= v_max^2, V_i = (Q_{i+1} - Q_i)/dt, for every V touching a free point.
  for (int i = first_free_ - 1; i <= first_free_ + free_count_ - 1; ++i) {
    const Eigen::Vector3d v =
        (q[static_cast<std::size_t>(i + 1)] - q[static_cast<std::size_t>(i)]) / dt_;
    c[row] = v.squaredNorm() - limits_.max_speed_mps * limits_.max_speed_mps;
    if (jac)
      for (int a = 0; a < 3; ++a) {
        if (const int f1 = freeIndex(i + 1); f1 >= 0)
          J(row, static_cast<std::size_t>(3 * f1 + a)) = 2 * v[a] / dt_;
        if (const int f0 = freeIndex(i); f0 >= 0)
          J(row, static_cast<std::size_t>(3 * f0 + a)) = -2 * v[a] / dt_;
      }
    ++row;
  }
  // |A_i|^2 <= a_max^2, A_i = (Q_{i+2} - 2 Q_{i+1} + Q_i)/dt^2.
  const double dt2 = dt_ * dt_;
  for (int i = first_free_ - 2; i <= first_free_ + free_count_ - 1; ++i) {
    const Eigen::Vector3d acc =
        (q[static_cast<std::size_t>(i + 2)] - 2.0 * q[static_cast<std::size_t>(i + 1)] +
         q[static_cast<std::size_t>(i)]) /
        dt2;
    c[row] = acc.squaredNorm() - limits_.max_accel_mps2 * limits_.max_accel_mps2;
    if (jac) {
      const double coeff[3] = {1.0, -2.0, 1.0};
      for (int k = 0; k < 3; ++k)
        if (const int fk = freeIndex(i + k); fk >= 0)
          for (int a = 0; a < 3; ++a)
            J(row, static_cast<std::size_t>(3 * fk + a)) += 2 * acc[a] * coeff[k] / dt2;
    }
    ++row;
  }
}

namespace {

struct Context {
  const TrajectoryObjective* objective;
  int evaluations = 0;
};

double costCallback(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  auto* ctx = static_cast<Context*>(data);
  ++ctx->evaluations;
  return ctx->objective->cost(x, grad.empty() ? nullptr : &grad);
}

void constraintCallback(unsigned /*m*/, double* result, unsigned /*n*/, const double* x,
                        double* grad, void* data) {
  // m and n are the objective's constraints() and dimension(): NLopt was set up with them.
  static_cast<Context*>(data)->objective->evaluateConstraints(x, result, grad);
}

const char* resultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval reached";
    case nlopt::FTOL_REACHED:
      return "ftol reached";
    case nlopt::XTOL_REACHED:
      return "xtol reached";
    case nlopt::MAXEVAL_REACHED:
      return "maxeval reached";
    case nlopt::MAXTIME_REACHED:
      return "maxtime reached";
    case nlopt::FAILURE:
      return "failure";
    case nlopt::INVALID_ARGS:
      return "invalid arguments";
    case nlopt::OUT_OF_MEMORY:
      return "out of memory";
    case nlopt::ROUNDOFF_LIMITED:
      return "roundoff limited";
    case nlopt::FORCED_STOP:
      return "forced stop";
    default:
      return "unknown";
  }
}

}  // namespace

OptimizeResult optimizeTrajectory(const PlanningProblem& problem, const VehicleLimits& limits,
                                  const OptimizerParams& params,
                                  const std::vector<Eigen::Vector3d>& initial,
                                  double knot_interval_s) {
  const auto t0 = std::chrono::steady_clock::now();
  OptimizeResult r;
  r.control_points = initial;
  const TrajectoryObjective objective(problem, limits, params, initial, knot_interval_s);
  r.planes = objective.planes();
  if (objective.dimension() == 0) {
    r.status = OptimizeStatus::kConverged;
    return r;
  }
  std::vector<double> x = objective.initialGuess();
  r.cost_before = objective.cost(x, nullptr);
  Context ctx{&objective};
  nlopt::opt opt(nlopt::AUGLAG, static_cast<unsigned>(x.size()));
  nlopt::opt local(nlopt::LD_LBFGS, static_cast<unsigned>(x.size()));
  local.set_xtol_rel(1e-5);
  local.set_maxeval(std::max(10, params.max_evaluations / 4));
  opt.set_local_optimizer(local);
  opt.set_min_objective(costCallback, &ctx);
  const std::vector<double> tol(static_cast<std::size_t>(objective.constraints()),
                                params.constraint_tolerance);
  opt.add_inequality_mconstraint(constraintCallback, &ctx, tol);
  opt.set_maxeval(params.max_evaluations);
  opt.set_maxtime(params.max_time_s);
  opt.set_xtol_rel(1e-5);
  double fval = 0.0;
  nlopt::result res = nlopt::FAILURE;
  try {
    res = opt.optimize(x, fval);
  } catch (const nlopt::roundoff_limited&) {
    res = nlopt::ROUNDOFF_LIMITED;
  } catch (const nlopt::forced_stop&) {
    res = nlopt::FORCED_STOP;
  } catch (const std::exception&) {
    res = nlopt::FAILURE;
  }
  r.nlopt_result = resultName(res);
  r.evaluations = ctx.evaluations;
  std::vector<double> c;
  objective.evaluateConstraints(x, c, nullptr);
  r.max_violation = c.empty() ? 0.0 : *std::max_element(c.begin(), c.end());
  r.cost_after = objective.cost(x, nullptr);
  std::vector<Eigen::Vector3d> q = objective.controlPoints(x);
  // The result must be at least as safe as the search's: limits and every segment.
  bool ok = res > 0 && r.max_violation <= 10 * params.constraint_tolerance;
  for (int j = 0; ok && j + 3 < static_cast<int>(q.size()); ++j)
    ok = segmentIsSafe(q, j, problem, limits);
  // The altitudes too (the cost has no term for them): no control point lower
  // than the band, or than the search put it where it climbs into the band.
  for (std::size_t j = 0; ok && j < q.size() && j < initial.size(); ++j)
    ok = q[j].z() <= limits.max_altitude_m + 1e-3 &&
         q[j].z() >= std::min(limits.min_altitude_m, initial[j].z()) - 1e-3;
  if (ok) {
    r.control_points = std::move(q);
    r.status = (res == nlopt::MAXEVAL_REACHED || res == nlopt::MAXTIME_REACHED)
                   ? OptimizeStatus::kStoppedAtLimit
                   : OptimizeStatus::kConverged;
  } else {
    r.status = res > 0 ? OptimizeStatus::kInfeasible : OptimizeStatus::kFailed;
  }
  r.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sf::planning
