#include "planner_core/planning/dodge.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sf::planning {

namespace {

/// Velocity toward `target`, changed by at most a * dt per knot interval.
Eigen::Vector3d stepToward(const Eigen::Vector3d& v, const Eigen::Vector3d& target, double dv) {
  const Eigen::Vector3d d = target - v;
  const double n = d.norm();
  return n <= dv ? target : Eigen::Vector3d(v + d * (dv / n));
}

/// A primitive: from the start state, toward velocity `target` for push_s,
/// then to rest; every velocity control point within the speed limit and
/// every change within the acceleration limit.
geometry::UniformBspline primitive(const DodgeProblem& pr, const Eigen::Vector3d& target,
                                   double push_s, const VehicleLimits& lim, double dt) {
  const auto q0 = geometry::UniformBspline::startControlPoints(pr.p, pr.v, pr.a, dt);
  std::vector<Eigen::Vector3d> q(q0.begin(), q0.end());
  Eigen::Vector3d v = (q[2] - q[1]) / dt;
  const double dv = lim.max_accel_mps2 * dt;
  const int push = static_cast<int>(std::lround(push_s / dt));
  for (int i = 0; i < 200; ++i) {
    const bool pushing = i < push;
    v = stepToward(v, pushing ? target : Eigen::Vector3d::Zero(), dv);
    if (v.norm() > lim.max_speed_mps) v *= lim.max_speed_mps / v.norm();
    q.push_back(q.back() + v * dt);
    if (!pushing && v.norm() < 1e-9) break;
  }
  q.push_back(q.back());  // at rest: the last three control points equal
  q.push_back(q.back());
  return geometry::UniformBspline(std::move(q), dt, pr.start_time_s);
}

}  // namespace

double dodgeClearance(const geometry::UniformBspline& traj, const DodgeProblem& pr,
                      const VehicleLimits& lim, const DodgeParams& params) {
  if (traj.empty()) return -1e9;
  const double r = lim.radius_m, keep_wall = r + params.wall_margin_m;
  double least = 1e9;
  const int n = static_cast<int>(std::floor(params.horizon_s / pr.step_s)) + 1;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p = traj.position(pr.start_time_s + k * pr.step_s);
    // The geofence as a wall: walls often stand on it, seen or not yet.
    if (pr.map->distance(p) < keep_wall) return -1e9;
    if ((p.head<2>() - pr.bounds.min.head<2>()).minCoeff() < keep_wall ||
        (pr.bounds.max.head<2>() - p.head<2>()).minCoeff() < keep_wall ||
        p.z() < lim.min_altitude_m - 1e-6 || p.z() > lim.max_altitude_m + 1e-6)
      return -1e9;
    for (const DodgePerson& person : pr.people) {
      if (person.at.empty() || p.z() > person.top_m + r) continue;
      const std::size_t j =
          std::min<std::size_t>(static_cast<std::size_t>(k), person.at.size() - 1);
      least = std::min(least, (p.head<2>() - person.at[j]).norm() - person.keep_m[j]);
    }
  }
  return least;
}

Dodge bestDodge(const DodgeProblem& pr, const VehicleLimits& lim, const DodgeParams& params) {
  Dodge best;
  const double dt = params.knot_interval_s;
  const double v = lim.max_speed_mps;
  double best_score = -1e18, best_travel = 0.0;
  auto consider = [&](const Eigen::Vector3d& target, double push_s, bool is_brake) {
    geometry::UniformBspline traj = primitive(pr, target, push_s, lim, dt);
    const double c = dodgeClearance(traj, pr, lim, params);
    if (is_brake) best.brake_clearance_m = c;
    if (c <= -1e8) return;
    // More clearance up to enough; then the shorter way; ties to the earlier
    // primitive (braking first).
    const double score = std::min(c, params.enough_m);
    const double travel = (traj.position(traj.endTime()) - pr.p).norm();
    if (best.trajectory.empty() || score > best_score + 1e-6 ||
        (score > best_score - 1e-6 && travel < best_travel - 1e-6)) {
      best.trajectory = std::move(traj);
      best.clearance_m = c;
      best.braking = is_brake;
      best_score = score;
      best_travel = travel;
    }
  };
  consider(Eigen::Vector3d::Zero(), 0.0, true);
  for (double push_s : params.push_s)
    for (int k = 0; k < params.directions; ++k) {
      const double a = 2.0 * std::numbers::pi * k / params.directions;
      const Eigen::Vector3d flat(std::cos(a), std::sin(a), 0.0);
      consider(flat * v, push_s, false);
      const Eigen::Vector3d up =
          Eigen::Vector3d(flat.x(), flat.y(), 0.0) *
              std::sqrt(std::max(0.0, v * v - params.climb_mps * params.climb_mps)) +
          Eigen::Vector3d(0.0, 0.0, params.climb_mps);
      consider(up, push_s, false);
    }
  return best;
}

}  // namespace sf::planning
