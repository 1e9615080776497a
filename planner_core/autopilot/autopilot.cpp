#include "planner_core/autopilot/autopilot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

namespace sf::autopilot {

const char* to_string(EventType t) {
  switch (t) {
    case EventType::kGoalSet:
      return "goal_set";
    case EventType::kPersonDetected:
      return "person_detected";
    case EventType::kCollisionPredicted:
      return "collision_predicted";
    case EventType::kReplanned:
      return "replanned";
    case EventType::kNoSafeTrajectory:
      return "no_safe_trajectory";
    case EventType::kResumed:
      return "resumed";
    case EventType::kGoalReached:
      return "goal_reached";
    case EventType::kEvading:
      return "evading";
    case EventType::kGoalMoved:
      return "goal_moved";
    case EventType::kSpeedRaised:
      return "speed_raised";
  }
  return "?";
}

const char* to_string(Mode m) {
  switch (m) {
    case Mode::kIdle:
      return "idle";
    case Mode::kFlying:
      return "flying";
    case Mode::kBraking:
      return "braking";
    case Mode::kArrived:
      return "arrived";
  }
  return "?";
}

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
// A plan starts on the current trajectory when the vehicle is this close to it,
// else from the vehicle's own state.
constexpr double kOnTrajectoryM = 0.3;
}  // namespace

Autopilot::Autopilot(const AutopilotParams& params, std::unique_ptr<perception::Detector> detector,
                     const geometry::Aabb& geofence)
    : params_(params),
      perception_(
          [&] {
            perception::PerceptionParams p = params.perception;
            if (params.static_baseline) p.keep_people_out_of_map = false;
            return p;
          }(),
          std::move(detector)),
      geofence_(geofence) {
  if (params_.use_route && !params_.static_baseline)
    route_grid_ = planning::RouteGrid(geofence, params_.route);
  planning::PhantomParams pp = params_.phantom;
  if (params_.static_baseline) pp.enabled = false;
  phantoms_ = planning::PhantomField(pp);
  reach_ = planning::UnseenReach(params_.unseen_reach);
  planning::TurnBackParams tb = params_.turn_back;
  if (params_.static_baseline) tb.enabled = false;
  turn_back_ = planning::TurnBackMemory(tb);
}

void Autopilot::setGoal(const Eigen::Vector3d& goal_m, double /*t_s*/, double max_speed_mps) {
  goal_ = asked_goal_ = goal_m;
  goal_moved_said_ = false;
  speed_raised_ = 0;
  route_ = {};
  route_stale_ = true;
  speed_limit_mps_ = std::max(0.0, max_speed_mps);
  mode_ = Mode::kFlying;
  last_plan_t_ = -1e9;  // plan at the next step
  turn_pending_ = params_.turn_first && !params_.static_baseline;
  turning_since_s_ = -1.0;
}

bool Autopilot::turningFirst(double t, const VehicleState& state) {
  if (!goal_ || (!turn_pending_ && turning_since_s_ < 0.0)) return false;
  const Eigen::Vector2d to = (*goal_ - state.position_m).head<2>();
  const double half = 0.5 * hfov_rad_ - params_.look_edge_rad;
  const double want = std::atan2(to.y(), to.x());
  const bool outside = std::abs(std::remainder(want - state.yaw_rad, 2.0 * M_PI)) > half;
  if (turn_pending_) {
    turn_pending_ = false;
    // Not when a person is watched: moving out of their way comes first.
    if (hfov_rad_ <= 0.0 || watching_ || to.norm() < params_.turn_first_min_m || !outside ||
        state.velocity_mps.head<2>().norm() > params_.turn_first_speed_mps)
      return false;
    turning_since_s_ = t;
    // Hold here (braking from what is left of the motion) while turning.
    brake(state, t);
    mode_ = Mode::kFlying;
  }
  if (!outside || t - turning_since_s_ > params_.turn_first_timeout_s) {
    turning_since_s_ = -1.0;
    return false;
  }
  yaw_ = facing_yaw_ = want;
  hold_.yaw_rad = want;
  return true;
}

void Autopilot::setHeading(double yaw_rad) {
  yaw_ = facing_yaw_ = yaw_rad;
  hold_.yaw_rad = yaw_rad;
}

void Autopilot::hold(const VehicleState& state, double t_now) {
  goal_.reset();
  asked_goal_.reset();
  brake(state, t_now);
  mode_ = Mode::kIdle;
}

void Autopilot::brake(const VehicleState& state, double /*t_now*/) {
  // Stop as the controller's acceleration limit allows, and hold there.
  const double v = state.velocity_mps.norm();
  const double a = params_.planner.limits.max_accel_mps2;
  hold_.position_m =
      state.position_m +
      (v > 1e-6 ? Eigen::Vector3d(state.velocity_mps * (v / (2 * a))) : Eigen::Vector3d::Zero());
  hold_.velocity_mps.setZero();
  hold_.accel_mps2.setZero();
  hold_.yaw_rad = yaw_;
  trajectory_ = geometry::UniformBspline();
  mode_ = Mode::kBraking;
}

Reference Autopilot::reference(double t) const {
  if (trajectory_.empty()) {
    // Holding, the heading still looks round (and watches) when it may.
    Reference r = hold_;
    if ((params_.look_around || looking_back_) && !params_.static_baseline) r.yaw_rad = yaw_;
    return r;
  }
  Reference r;
  r.position_m = trajectory_.position(t);
  r.velocity_mps = t <= trajectory_.endTime() ? trajectory_.velocity(t) : Eigen::Vector3d::Zero();
  r.accel_mps2 = t <= trajectory_.endTime() ? trajectory_.acceleration(t) : Eigen::Vector3d::Zero();
  r.yaw_rad = yaw_;
  return r;
}

bool Autopilot::evade(double t, const VehicleState& state) {
  // Escape points around the UAV, the ones farthest from people's predicted
  // paths first; the first with a safe trajectory wins.
  const auto moving = perception_.dynamicTracks();
  const bool turned_back = params_.turn_back.plan_around && !turn_back_.people().empty();
  if (moving.empty() && !turned_back) return false;
  const auto& lim = params_.planner.limits;
  struct Candidate {
    Eigen::Vector3d p;
    double clearance;
  };
  std::vector<Candidate> candidates;
  // At the vehicle's height, or into the altitude band from below it (a
  // landing aborted low: fleeing along the floor is no way out).
  const Eigen::Vector3d from(state.position_m.x(), state.position_m.y(),
                             state.position_m.z() < lim.min_altitude_m
                                 ? lim.min_altitude_m + 0.1
                                 : std::min(state.position_m.z(), lim.max_altitude_m));
  for (int k = 0; k < 8; ++k) {
    const double a = k * std::numbers::pi / 4;
    const Eigen::Vector3d p =
        from + params_.evade_radius_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    // The geofence's edge is often a wall not seen yet (escapes go sideways and
    // back, out of the view): an escape keeps the wall clearance from it too.
    const double keep = lim.radius_m + lim.static_margin_m;
    const geometry::Aabb inside{geofence_.min + Eigen::Vector3d(keep, keep, 0.0),
                                geofence_.max - Eigen::Vector3d(keep, keep, 0.0)};
    if (!inside.contains(p) || perception_.localMap().distance(p) < keep) continue;
    double c = 1e9;
    for (const perception::Track* tr : moving)
      for (double tau = 0; tau <= params_.evade_rank_horizon_s + 1e-9; tau += 0.25)
        c = std::min(c, (expectedPosition(*tr, t + tau) - p.head<2>()).norm());
    if (turned_back)
      for (double tau = 0; tau <= params_.evade_rank_horizon_s + 1e-9; tau += 0.25)
        if (const auto q = turn_back_.nearest(p.head<2>(), t + tau)) c = std::min(c, q->second);
    candidates.push_back({p, c});
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const auto& x, const auto& y) { return x.clearance > y.clearance; });
  if (candidates.size() > 4) candidates.resize(4);
  std::vector<planning::PlanInfo> tried;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (i == 1) {
      // The first escape failed: one distance field for the others and the
      // last resort's tries, each one's region (its start, within kOnTrajectoryM of
      // the vehicle, to its escape point, grown by the margin) inside it.
      const auto t0 = Clock::now();
      const Eigen::Vector3d grow =
          Eigen::Vector3d::Constant(params_.map_region_margin_m + kOnTrajectoryM);
      geometry::Aabb all{state.position_m, state.position_m};
      for (std::size_t k = 0; k < candidates.size(); ++k) {
        all.min = all.min.cwiseMin(candidates[k].p);
        all.max = all.max.cwiseMax(candidates[k].p);
      }
      perception_.localMap().updateDistanceField({all.min - grow, all.max + grow});
      timings_.planning_ms += msSince(t0);
    }
    if (replan(t, state, candidates[i].p)) return true;
    tried.push_back(last_attempt_);
  }
  if (!params_.last_resort_dodge) return false;
  // Last resort, rather than wait in a person's way: the same escapes planned
  // around where people are expected (their uncertainty capped small), the
  // way out checked the same way. A runner seen late leaves no room for the
  // full uncertainty; sitting still in their path is worse than a dodge.
  const std::vector<planning::MovingObstacle> full = obstacles_;  // the tries' prisms
  tight_ = true;
  std::vector<planning::MovingObstacle> small;  // needed only for a try people refused
  if (std::any_of(tried.begin(), tried.end(), [](const planning::PlanInfo& p) {
        return p.search_status != planning::SearchStatus::kReachedGoal && p.people_rejections > 0;
      })) {
    const auto t0 = Clock::now();
    small = forecast(t, forecastSegments(), planStart(t, state).head<2>());
    timings_.planning_ms += msSince(t0);
  }
  bool dodged = false;
  for (std::size_t i = 0; i < candidates.size() && !dodged; ++i)
    dodged = canDiffer(tried[i], full, small) && replan(t, state, candidates[i].p);
  tight_ = false;
  return dodged;
}

bool Autopilot::canDiffer(const planning::PlanInfo& tried,
                          const std::vector<planning::MovingObstacle>& prisms,
                          const std::vector<planning::MovingObstacle>& smaller) {
  // A search that failed runs again exactly the same with smaller prisms when
  // no prism refused any of its segments (the map did), or when the prisms are
  // the same on every segment it checked against people.
  if (tried.search_status == planning::SearchStatus::kReachedGoal) return true;
  if (tried.people_rejections == 0) return false;
  if (prisms.size() != smaller.size()) return true;
  const auto up_to = static_cast<std::size_t>(tried.deepest_people_check);
  for (std::size_t o = 0; o < prisms.size(); ++o) {
    const auto& a = prisms[o].segment_hulls;
    const auto& b = smaller[o].segment_hulls;
    for (std::size_t j = 0; j <= up_to && (j < a.size() || j < b.size()); ++j)
      if (j >= a.size() || j >= b.size() || a[j].footprint != b[j].footprint ||
          a[j].z_max_m != b[j].z_max_m)
        return true;
  }
  return false;
}

bool Autopilot::reflex(double t, const VehicleState& state, bool over_escape) {
  if (!params_.use_reflex || params_.static_baseline) return false;
  const auto moving = perception_.dynamicTracks();
  if (moving.empty()) return false;
  const auto t0 = Clock::now();
  struct Timed {  // the reflex is planning time too
    CycleTimings& timings;
    Clock::time_point t0;
    ~Timed() {
      timings.planning_ms += msSince(t0);
      timings.planned = true;
    }
  } timed{timings_, t0};
  const auto& lim = params_.planner.limits;
  planning::DodgeProblem pr;
  pr.start_time_s = t;
  pr.p = state.position_m;
  pr.v = state.velocity_mps;
  if (onTrajectory(t, state)) {
    pr.p = trajectory_.position(t);
    pr.v = trajectory_.velocity(t);
    pr.a = trajectory_.acceleration(t);
  }
  pr.map = &perception_.localMap();
  pr.bounds = geofence_;
  const perception::Predictor& predictor = perception_.predictor();
  const auto& rp = params_.reflex_params;
  const int n = static_cast<int>(std::floor(rp.horizon_s / pr.step_s)) + 1;
  for (const perception::Track* tr : moving) {
    // A track lost for long says little of where anyone is: dodging a stale
    // one can take the vehicle into someone it does not see.
    if (tr->status == perception::TrackStatus::kLost &&
        t - tr->last_update_s > params_.watch_lost_s)
      continue;
    planning::DodgePerson person;
    person.top_m = tr->height_m;
    for (int k = 0; k < n; ++k) {
      const auto pred = predictor.at(*tr, t + k * pr.step_s);
      person.at.push_back(pred.position_m);
      person.keep_m.push_back(
          0.5 * tr->width_m + lim.radius_m +
          std::min(predictor.params().sigma_scale * pred.sigma_m, params_.reflex_sigma_cap_m));
    }
    pr.people.push_back(std::move(person));
  }
  if (pr.people.empty()) return false;
  // An escape just planned: its first segment may run into a person (it is not
  // held back by their prism); kept unless it would touch them.
  const double escape_clearance =
      over_escape ? planning::dodgeClearance(trajectory_, pr, lim, rp) : 0.0;
  if (over_escape && escape_clearance >= 0.0) return false;
  // The walls where the primitives go (the last plan's field may not reach).
  const Eigen::Vector3d reach = Eigen::Vector3d::Constant(2.5);
  perception_.localMap().updateDistanceField({pr.p - reach, pr.p + reach});
  const planning::Dodge d = planning::bestDodge(pr, lim, rp);
  if (over_escape) {
    if (d.trajectory.empty() || d.braking || d.clearance_m < escape_clearance + 0.1) return false;
    trajectory_ = d.trajectory;
    return true;
  }
  if (d.trajectory.empty() || d.brake_clearance_m >= params_.reflex_engage_m) return false;
  // Going on with the primitive chosen before, until it ends, while it keeps
  // about as much.
  if (reflexing_ && !trajectory_.empty() && t < trajectory_.endTime() &&
      planning::dodgeClearance(trajectory_, pr, lim, rp) >= d.clearance_m - 0.05)
    return true;
  if (d.braking) return false;
  trajectory_ = d.trajectory;
  return true;
}

void Autopilot::updateRoute(const VehicleState& state) {
  if (route_grid_.empty()) return;
  const bool feed = frames_ % params_.route_every_n_frames == 0;
  if (!feed && !route_stale_) return;
  const auto t0 = Clock::now();
  if (feed) {
    const auto& map = perception_.localMap();
    map.summarizeColumns(params_.route.slice_voxels, params_.route.occupied_logodds, &columns_);
    route_grid_.update(columns_, map.sliceFloorM(),
                       params_.route.slice_voxels * map.params().resolution_m);
  }
  if (goal_) {
    // Searched at the heights the vehicle flies between here and the goal,
    // keeping its radius and wall margin (and half a cell: walls are cells).
    const auto& lim = params_.planner.limits;
    const double pad = lim.radius_m + 0.1;
    const planning::HeightBand band{std::min(state.position_m.z(), goal_->z()) - pad,
                                    std::max(state.position_m.z(), goal_->z()) + pad};
    route_ = route_grid_.route(state.position_m.head<2>(), goal_->head<2>(), band,
                               lim.radius_m + lim.static_margin_m + 0.5 * route_grid_.resolution());
    route_stale_ = false;
  }
  timings_.route_ms = msSince(t0);
}

std::vector<geometry::Aabb> Autopilot::trackedFootprints(double t) const {
  std::vector<geometry::Aabb> tracked;
  for (const perception::Track* tr : perception_.dynamicTracks()) {
    const Eigen::Vector2d c = tr->positionAt(t);
    const double r = 0.5 * tr->width_m + 0.3;
    tracked.push_back({Eigen::Vector3d(c.x() - r, c.y() - r, 0.0),
                       Eigen::Vector3d(c.x() + r, c.y() + r, tr->height_m)});
  }
  return tracked;
}

void Autopilot::updateReach(double t, const VehicleState& state) {
  const int every = std::max(1, params_.look_around_every_n_frames);
  if (!(params_.look_around || params_.look_ahead_reach) || params_.static_baseline ||
      frames_ % every != 0)
    return;
  const auto t0 = Clock::now();
  reach_.update(perception_.localMap(), every, t, trackedFootprints(t), state.position_m.head<2>());
  timings_.reach_ms = msSince(t0);
}

void Autopilot::updatePhantoms(double t, const VehicleState& state) {
  if (!phantoms_.params().enabled || frames_ % params_.phantom_every_n_frames != 0) return;
  const auto t0 = Clock::now();
  // Tracked people are covered by their predictions: their cells are not
  // possible unseen people.
  const std::vector<geometry::Aabb> tracked = trackedFootprints(t);
  // The direction of travel: the trajectory's, else toward the goal, else
  // none (every possible person counts).
  Eigen::Vector2d dir = Eigen::Vector2d::Zero();
  if (!trajectory_.empty() && t < trajectory_.endTime())
    dir = trajectory_.velocity(t + 0.3).head<2>();
  if (dir.norm() < 0.3) dir = state.velocity_mps.head<2>();
  if (dir.norm() < 0.3 && goal_) dir = (goal_->head<2>() - state.position_m.head<2>());
  dir = dir.norm() > 0.3 ? Eigen::Vector2d(dir.normalized()) : Eigen::Vector2d::Zero();
  if (hfov_rad_ > 0) phantoms_.setCone(0.5 * hfov_rad_);
  phantoms_.update(perception_.localMap(), frame_rate_hz_, tracked, state.position_m.head<2>(),
                   dir);
  timings_.phantom_ms = msSince(t0);
}

bool Autopilot::wayOutIsSafe(const geometry::UniformBspline& traj, double t_now, std::string* why,
                             bool phantoms) const {
  if (traj.empty()) return false;
  const auto& lim = params_.planner.limits;
  const auto& map = perception_.localMap();
  const perception::Predictor& predictor = perception_.predictor();
  const auto moving = perception_.dynamicTracks();
  auto clear = [&](const Eigen::Vector3d& p, double tau) {
    if (map.distance(p) < lim.radius_m) {
      if (why) *why = "the map";
      return false;
    }
    if (phantoms && !phantoms_.outOfReach(p.head<2>(), tau, lim.radius_m)) {
      if (why) *why = "a place the camera has not seen lately";
      return false;
    }
    for (const perception::Track* tr : moving) {
      if (p.z() > tr->height_m + lim.radius_m) continue;
      const auto pred = predictor.at(*tr, t_now + tau);
      const double cap = tight_ ? params_.dodge_max_sigma_m : 0.3;
      const double keep = 0.5 * tr->width_m + lim.radius_m +
                          predictor.params().sigma_scale * std::min(pred.sigma_m, cap);
      if ((p.head<2>() - pred.position_m).norm() < keep) {
        if (why) *why = "person " + std::to_string(tr->id);
        return false;
      }
    }
    return true;
  };
  for (const WayOutPoint& q : wayOut(traj, t_now))
    if (!clear(q.p, q.tau_s)) return false;
  return true;
}

std::vector<Autopilot::WayOutPoint> Autopilot::wayOut(const geometry::UniformBspline& traj,
                                                      double t_now) const {
  std::vector<WayOutPoint> out;
  if (traj.empty()) return out;
  // Follow the trajectory for the commit time ...
  const double t_c = std::min(t_now + params_.commit_s, traj.endTime());
  for (double t = t_now; t < t_c; t += 0.05) out.push_back({traj.position(t), t - t_now});
  // ... then brake in a straight line at the vehicle's deceleration.
  const Eigen::Vector3d p_c = traj.position(t_c);
  const Eigen::Vector3d v_c = t_c < traj.endTime() ? traj.velocity(t_c) : Eigen::Vector3d::Zero();
  const double v = v_c.norm(), a = params_.planner.limits.max_accel_mps2;
  const double stop_s = v / a;
  const Eigen::Vector3d u = v > 1e-6 ? Eigen::Vector3d(v_c / v) : Eigen::Vector3d::Zero();
  for (double s = 0.0;; s += 0.05) {
    const double ss = std::min(s, stop_s);
    out.push_back({p_c + u * (v * ss - 0.5 * a * ss * ss), (t_c - t_now) + ss});
    if (s >= stop_s) break;
  }
  return out;
}

Eigen::Vector3d Autopilot::localGoal(const Eigen::Vector3d& from, double horizon_m) const {
  const double horizon = horizon_m > 0.0 ? horizon_m : params_.horizon_m;
  Eigen::Vector3d to = *goal_ - from;
  double dist = to.norm();
  if (route_ && route_.points.size() > 2) {
    // Along the route: its farthest point within the horizon seen in a
    // straight line (the route bends around what is in the way).
    const auto& lim = params_.planner.limits;
    const Eigen::Vector2d p =
        route_grid_.lookAhead(route_, from.head<2>(), horizon,
                              lim.radius_m + lim.static_margin_m + 0.5 * route_grid_.resolution());
    const double flat = (goal_->head<2>() - from.head<2>()).norm();
    const double frac = flat > 1e-6 ? std::min(1.0, (p - from.head<2>()).norm() / flat) : 1.0;
    Eigen::Vector3d target(p.x(), p.y(), from.z() + frac * (goal_->z() - from.z()));
    if ((target - *goal_).norm() < 1e-6) return *goal_;
    to = target - from;
    dist = to.norm();
    if (dist < 1e-6) return *goal_;
    const double clearance = lim.radius_m + lim.static_margin_m + 0.05;
    for (double s = dist; s > 1.0; s -= 0.25) {
      const Eigen::Vector3d q = from + to * (s / dist);
      if (perception_.localMap().distance(q) >= clearance) return q;
    }
    return target;
  }
  if (dist <= horizon) return *goal_;
  // On the line to the goal at the horizon; stepped back to free space if needed.
  const auto& lim = params_.planner.limits;
  const double clearance = lim.radius_m + lim.static_margin_m + 0.05;
  for (double s = horizon; s > 1.0; s -= 0.25) {
    const Eigen::Vector3d p = from + to * (s / dist);
    if (perception_.localMap().distance(p) >= clearance) return p;
  }
  return from + to * (horizon / dist);
}

void Autopilot::relaxGoal(double t, std::vector<Event>* events) {
  if (!asked_goal_ || params_.goal_relax_m <= 0.0 || params_.static_baseline) return;
  const auto& map = perception_.localMap();
  const Eigen::Vector3d asked = *asked_goal_;
  if (!map.inWindow(asked)) return;
  const auto& lim = params_.planner.limits;
  const double need = lim.radius_m + lim.static_margin_m + 0.05;
  const double res = map.params().resolution_m;
  const double reach = need + params_.goal_relax_m;
  // The occupied voxels' centres near the goal, as the distance field sees
  // them (the floor left out).
  std::vector<Eigen::Vector3d> walls;
  const Eigen::Vector3i
      lo = ((asked - Eigen::Vector3d(reach, reach, need)) / res).array().floor().cast<int>(),
      hi = ((asked + Eigen::Vector3d(reach, reach, need)) / res).array().floor().cast<int>();
  for (int i = lo.x(); i <= hi.x(); ++i)
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int k = lo.z(); k <= hi.z(); ++k) {
        const Eigen::Vector3d c = (Eigen::Vector3d(i, j, k).array() + 0.5) * res;
        if (c.z() >= map.sliceFloorM() && map.isOccupied(c)) walls.push_back(c);
      }
  auto clearance = [&](const Eigen::Vector3d& p) {
    double d = 1e9;
    for (const auto& w : walls) d = std::min(d, (p - w).norm());
    return d;
  };
  Eigen::Vector3d flown = asked;
  if (clearance(asked) < need) {
    // The nearest ring around the goal with a point that keeps the clearance;
    // on it, the point that keeps the most.
    const double step = 0.05;
    const int bearings = 32;
    double best = -1.0;
    for (double r = step; r <= params_.goal_relax_m + 1e-9 && best < 0.0; r += step)
      for (int b = 0; b < bearings; ++b) {
        const double a = 2.0 * std::numbers::pi * b / bearings;
        const Eigen::Vector3d p = asked + r * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
        if (!geofence_.contains(p)) continue;
        const double c = clearance(p);
        if (c >= need && c > best) {
          best = c;
          flown = p;
        }
      }
  }
  if ((flown - *goal_).norm() < 1e-9) return;
  goal_ = flown;
  route_stale_ = true;
  // Said once, when it is news: a few centimetres are within the tolerance.
  if ((flown - asked).norm() > 0.15 && !goal_moved_said_) {
    goal_moved_said_ = true;
    events->push_back({EventType::kGoalMoved, t, -1, flown});
  }
}

namespace {

/// `t` turned round at time `turn_s` (on its constant-velocity way): from
/// there on walking back at the same speed, its uncertainty as it is.
perception::Track walkingBack(const perception::Track& t, double turn_s) {
  perception::Track back = t;
  perception::ConstantVelocityKF::Vec4 x = t.kf.state();
  x.head<2>() += 2.0 * (turn_s - t.last_update_s) * x.tail<2>();
  x.tail<2>() = -x.tail<2>();
  back.kf = perception::ConstantVelocityKF::withState(t.kf, x);
  return back;
}

}  // namespace

std::optional<perception::Track> Autopilot::turnedRound(const perception::Track& t,
                                                        const Eigen::Vector2d& from,
                                                        double at_s) const {
  const Eigen::Vector2d rel = t.positionAt(at_s) - from;
  const Eigen::Vector2d v = t.kf.velocity();
  if (!params_.reversal_hypothesis || params_.static_baseline ||
      (t.status != perception::TrackStatus::kConfirmed &&
       t.status != perception::TrackStatus::kLost) ||
      !t.isMoving() || rel.norm() > params_.reversal_range_m || v.norm() < 0.4 ||
      v.dot(rel) < 0.5 * v.norm() * rel.norm())
    return std::nullopt;
  return walkingBack(t, t.last_update_s);
}

std::optional<double> Autopilot::meetsWall(const perception::Track& t, double until_s) const {
  const auto& map = perception_.localMap();
  const double body = 0.5 * t.width_m;
  const double z = std::min(1.0, 0.5 * t.height_m);
  for (double at = t.last_update_s; at <= until_s + 1e-9; at += 0.1) {
    const Eigen::Vector2d q = t.positionAt(at);
    if (q.x() < geofence_.min.x() + body || q.x() > geofence_.max.x() - body ||
        q.y() < geofence_.min.y() + body || q.y() > geofence_.max.y() - body)
      return at;
    const Eigen::Vector3d c(q.x(), q.y(), z);
    if (map.inWindow(c) && map.distance(c) < body) return at;
  }
  return std::nullopt;
}

std::vector<planning::MovingObstacle> Autopilot::forecast(double t0, int segments,
                                                          const Eigen::Vector2d& from) const {
  std::vector<planning::MovingObstacle> out;
  if (params_.static_baseline) return out;
  perception::PredictionParams pp = perception_.predictor().params();
  pp.extra_margin_m += params_.planner.limits.radius_m + params_.dynamic_margin_m;
  if (tight_) pp.max_sigma_m = std::min(pp.max_sigma_m, params_.dodge_max_sigma_m);
  const perception::Predictor predictor(pp);
  const double dt = params_.planner.search.knot_interval_s;
  for (const perception::Track* t : perception_.dynamicTracks()) {
    planning::MovingObstacle o;
    o.track_id = t->id;
    o.segment_hulls.reserve(static_cast<std::size_t>(segments));
    for (int j = 0; j < segments; ++j)
      o.segment_hulls.push_back(predictor.hull(*t, t0 + j * dt, t0 + (j + 1) * dt));
    out.push_back(std::move(o));
    // The same person turned round where their way meets a wall.
    if (params_.wall_turn_hypothesis && t->isMoving() && t->kf.velocity().norm() >= 0.4) {
      const double end = t0 + segments * dt;
      if (const auto hit = meetsWall(*t, end)) {
        const perception::Track back = walkingBack(*t, *hit);
        planning::MovingObstacle w;
        w.track_id = t->id;
        for (int j = 0; j < segments; ++j) {
          w.segment_hulls.push_back(predictor.hull(back, t0 + j * dt, t0 + (j + 1) * dt));
          if (t0 + (j + 1) * dt < *hit) w.segment_hulls.back().footprint.clear();
        }
        out.push_back(std::move(w));
      }
    }
    // The same person turned round, when near ahead and walking away.
    const auto back = turnedRound(*t, from, t0);
    if (!back) continue;
    planning::MovingObstacle r;
    r.track_id = t->id;
    const int turned =
        std::min(segments, static_cast<int>(std::ceil(params_.reversal_horizon_s / dt - 1e-9)));
    for (int j = 0; j < turned; ++j)
      r.segment_hulls.push_back(predictor.hull(*back, t0 + j * dt, t0 + (j + 1) * dt));
    out.push_back(std::move(r));
  }
  // Those lost from view, turned back on their way.
  if (!params_.turn_back.plan_around) return out;
  auto back = turn_back_.obstacles(t0, segments, dt, pp.extra_margin_m);
  out.insert(out.end(), std::make_move_iterator(back.begin()), std::make_move_iterator(back.end()));
  return out;
}

bool Autopilot::notSeenFree(const Eigen::Vector3d& p, bool lately) const {
  // Unknown or an obstacle; `lately`: or not seen lately (someone may have
  // walked in).
  const auto& map = perception_.localMap();
  if (!map.inWindow(p) || map.logOdds(p) >= 0.0f) return true;
  return lately && (map.framesSinceSeen(p) > params_.look_recent_frames ||
                    (params_.look_ahead_reach && !reach_.empty() && reach_.possible(p.head<2>())));
}

double Autopilot::seenFreeAhead(double t, const VehicleState& state, Eigen::Vector3d* first_unseen,
                                bool lately) const {
  // Along the committed trajectory (else straight along the velocity), the
  // length of path whose voxels the camera has seen free lately, up to the
  // first one it has not. The vehicle's width counts: beside the path, a
  // radius out on either side, must have been seen free too (a pillar's face
  // alongside the path is as hard as one across it).
  const double side = params_.planner.limits.radius_m;
  Eigen::Vector3d prev = state.position_m;
  double length = 0.0;
  const double dt = 0.05;
  auto unseen = [&](const Eigen::Vector3d& p) { return notSeenFree(p, lately); };
  for (double tau = dt; tau <= params_.check_horizon_s + 1e-9; tau += dt) {
    const double at = std::min(t + tau, trajectory_.empty() ? 0.0 : trajectory_.endTime());
    const Eigen::Vector3d p = trajectory_.empty() ? state.position_m + state.velocity_mps * tau
                                                  : trajectory_.position(at);
    Eigen::Vector2d along = (p - prev).head<2>();
    if (along.norm() < 1e-6 && !trajectory_.empty()) along = trajectory_.velocity(at).head<2>();
    const Eigen::Vector3d across = along.norm() > 1e-6
                                       ? Eigen::Vector3d(-along.y(), along.x(), 0.0).normalized()
                                       : Eigen::Vector3d::Zero();
    for (const double k : {0.0, 1.0, -1.0}) {
      const Eigen::Vector3d q = p + k * side * across;
      if (!unseen(q)) continue;
      if (first_unseen) *first_unseen = q;
      return length;
    }
    length += (p - prev).norm();
    prev = p;
  }
  return 1e9;  // seen free over the whole horizon
}

double Autopilot::unseenSpeedCap(double t, const VehicleState& state) const {
  if (!params_.look_speed_cap || hfov_rad_ <= 0.0 || params_.static_baseline || !goal_) return 1e9;
  // Where the next plan goes: on along the trajectory while it moves, else
  // (from a hover, or held at a trajectory's end) toward the local goal.
  const Eigen::Vector3d& at = state.position_m;
  Eigen::Vector2d flying = Eigen::Vector2d::Zero();
  if (!trajectory_.empty() && t < trajectory_.endTime())
    flying = trajectory_.velocity(std::min(t + 0.3, trajectory_.endTime())).head<2>();
  const bool moving = flying.norm() > 0.3;
  Eigen::Vector2d dir = moving ? flying : Eigen::Vector2d((localGoal(at) - at).head<2>());
  if (dir.norm() < 0.3) return 1e9;
  dir.normalize();
  Eigen::Vector3d unseen = at;
  double free_m = 1e9;
  if (moving) {
    free_m = seenFreeAhead(t, state, &unseen, /*lately=*/false);
  } else {
    const Eigen::Vector3d along(dir.x(), dir.y(), 0.0), across(-dir.y(), dir.x(), 0.0);
    const double side = params_.planner.limits.radius_m;
    for (double s = 0.0; s <= 3.0 && free_m > 1e8; s += 0.05)
      for (const double k : {0.0, 1.0, -1.0})
        if (notSeenFree(at + s * along + k * side * across, /*lately=*/false)) {
          free_m = s;
          unseen = at + s * along;
          break;
        }
  }
  if (free_m > 1e8) return 1e9;
  // How far the camera must turn before that place is in view (right beside
  // the vehicle: the way it goes).
  const Eigen::Vector2d to = (unseen - at).head<2>();
  const double bearing =
      to.norm() >= 0.3 ? std::atan2(to.y(), to.x()) : std::atan2(dir.y(), dir.x());
  const double half = std::max(0.0, 0.5 * hfov_rad_ - params_.look_edge_rad);
  const double off = std::abs(std::remainder(bearing - state.yaw_rad, 2.0 * M_PI)) - half;
  if (off <= 0.0) return 1e9;
  // v T + v^2 / 2a = room, T the turn and the latency: stopped short of it.
  const double a = params_.planner.limits.max_accel_mps2;
  const double T = off / params_.look_yaw_rate_radps + params_.look_latency_s;
  const double room = std::max(0.0, free_m - params_.planner.limits.radius_m);
  const double v = a * (-T + std::sqrt(T * T + 2.0 * room / a));
  return std::max(v, params_.look_min_speed_mps);
}

void Autopilot::updateHeading(double t, const VehicleState& state) {
  // What the camera looks at now (the look sectors' record).
  if (params_.look_sectors > 0 && hfov_rad_ > 0.0) {
    looked_s_.resize(static_cast<std::size_t>(params_.look_sectors), -1.0);
    for (int k = 0; k < params_.look_sectors; ++k) {
      const double bearing = 2.0 * M_PI * k / params_.look_sectors;
      if (std::abs(std::remainder(bearing - state.yaw_rad, 2.0 * M_PI)) <
          0.5 * hfov_rad_ - params_.look_edge_rad)
        looked_s_[static_cast<std::size_t>(k)] = t;
    }
  }
  // Look where the danger is (perception-aware heading, after PANTHER): at the
  // tracked person whose predicted path comes closest to the UAV's over the
  // next seconds, when that is close; otherwise where the UAV flies.
  // The static baseline ranks by where people were seen, as it plans.
  const perception::Track* threat = nullptr;
  double threat_d = params_.threat_distance_m;
  for (const perception::Track* tr : perception_.dynamicTracks()) {
    if (tr->status != perception::TrackStatus::kConfirmed) continue;
    for (double tau = 0.0; tau <= params_.check_horizon_s + 1e-9; tau += 0.1) {
      const Eigen::Vector3d me =
          trajectory_.empty() ? state.position_m : trajectory_.position(t + tau);
      const double d = (expectedPosition(*tr, t + tau) - me.head<2>()).norm();
      if (d < threat_d) {
        threat_d = d;
        threat = tr;
      }
    }
  }
  // With no threat and exactly one person known, keep that person in view while
  // near: one who passed may turn back, and the camera only sees ahead. A lost
  // track is watched only while it is fresh: the longer unseen, the less it
  // says where anyone is (a false person beside a pillar is lost for good).
  std::vector<const perception::Track*> known;
  for (const perception::Track* tr : perception_.dynamicTracks())
    if (tr->status == perception::TrackStatus::kConfirmed ||
        (tr->status == perception::TrackStatus::kLost &&
         t - tr->last_update_s <= params_.watch_lost_s))
      known.push_back(tr);
  auto now = [&](const perception::Track& tr) -> Eigen::Vector2d {
    return params_.static_baseline ? tr.kf.position() : tr.positionAt(t);
  };
  if (!threat && known.size() == 1 &&
      (now(*known[0]) - state.position_m.head<2>()).norm() < params_.watch_distance_m)
    threat = known[0];
  // With nobody tracked to watch, where someone lost from view would be now
  // had they turned back, when that comes near the way ahead.
  std::optional<Eigen::Vector2d> look_at;
  if (!threat && params_.turn_back.look) {
    double nearest = params_.threat_distance_m;
    for (double tau = 0.0; tau <= params_.check_horizon_s + 1e-9; tau += 0.25) {
      const Eigen::Vector3d me =
          trajectory_.empty() ? state.position_m : trajectory_.position(t + tau);
      if (const auto q = turn_back_.nearest(me.head<2>(), t + tau); q && q->second < nearest) {
        nearest = q->second;
        if (const auto q_now = turn_back_.nearest(me.head<2>(), t)) look_at = q_now->first;
      }
    }
  }
  watching_ = threat != nullptr || look_at.has_value();
  looking_back_ = !threat && look_at.has_value();

  Eigen::Vector2d dir = state.velocity_mps.head<2>();
  if (!trajectory_.empty()) dir = trajectory_.velocity(t + 0.3).head<2>();
  const bool travelling = dir.norm() > 0.3;
  const double travel_yaw = travelling ? std::atan2(dir.y(), dir.x()) : yaw_;
  if (!threat && !look_at) {
    double want = travelling ? travel_yaw : facing_yaw_;
    // Held short of its goal (an escape flown, braked, a plan refused): toward
    // where it means to go, so that what stood in the way is seen again (not
    // at the wall it escaped toward: narrow_passage, seed 20, held 55 s
    // facing it while the passage it could not see stayed blocked in the map
    // by a walker gone long since).
    const bool held = !travelling && goal_ && (mode_ == Mode::kFlying || mode_ == Mode::kBraking);
    if (!held) held_since_s_ = -1.0;
    if (held && held_since_s_ < 0.0) held_since_s_ = t;
    if (held && params_.look_toward_goal_after_s > 0.0 &&
        t - held_since_s_ >= params_.look_toward_goal_after_s) {
      const Eigen::Vector2d d = (localGoal(state.position_m) - state.position_m).head<2>();
      if (d.norm() > 0.5) want = std::atan2(d.y(), d.x());
    }
    yaw_ = facing_yaw_ = want;
    // In place, with nobody to watch: toward where someone could be coming from.
    if (!travelling && params_.look_around && !reach_.empty() &&
        looked_s_.size() == static_cast<std::size_t>(params_.look_sectors)) {
      double best = 0.0;
      for (int k = 0; k < params_.look_sectors; ++k) {
        const double bearing = 2.0 * M_PI * k / params_.look_sectors;
        const double open =
            reach_.openDistance(state.position_m.head<2>(), bearing, params_.look_open_m);
        if (open < params_.look_min_open_m) continue;
        const double age = looked_s_[static_cast<std::size_t>(k)] < 0.0
                               ? 1e3
                               : t - looked_s_[static_cast<std::size_t>(k)];
        const double score = std::min(age, 1e3) * open / params_.look_open_m;
        if (age > params_.look_around_age_s && score > best) {
          best = score;
          yaw_ = bearing;
        }
      }
    }
    return;
  }
  held_since_s_ = -1.0;  // watching someone: not a hold to look past
  const Eigen::Vector2d to = (threat ? now(*threat) : *look_at) - state.position_m.head<2>();
  double want = std::atan2(to.y(), to.x());
  // Fly where you have looked: faster than it could stop within the space seen
  // free ahead, the direction of travel stays in view; the threat is watched
  // with what is left of the field of view.
  const double v = state.velocity_mps.head<2>().norm();
  if (travelling && hfov_rad_ > 0) {
    const double a = params_.planner.limits.max_accel_mps2;
    const double stop = v * v / (2.0 * a) + v * params_.look_latency_s +
                        params_.planner.limits.radius_m + params_.look_margin_m;
    Eigen::Vector3d unseen = state.position_m;
    if (seenFreeAhead(t, state, &unseen) < stop) {
      // Keep in view the first place along the way not seen free lately
      // (ahead, or beside the path within the vehicle's width), else the
      // direction of travel.
      const Eigen::Vector2d to_unseen = (unseen - state.position_m).head<2>();
      const double keep =
          to_unseen.norm() > 0.3 ? std::atan2(to_unseen.y(), to_unseen.x()) : travel_yaw;
      const double half = std::max(0.0, 0.5 * hfov_rad_ - params_.look_edge_rad);
      const double off = std::remainder(want - keep, 2.0 * M_PI);
      want = keep + std::clamp(off, -half, half);
    }
  }
  yaw_ = facing_yaw_ = want;
}

Eigen::Vector2d Autopilot::expectedPosition(const perception::Track& tr, double t) const {
  if (params_.static_baseline) return tr.kf.position();
  return perception_.predictor().at(tr, t).position_m;
}

bool Autopilot::trajectoryIsSafe(double t_now, int* track_hit) const {
  if (trajectory_.empty()) return false;
  const auto& lim = params_.planner.limits;
  // Past its end the vehicle holds where the trajectory ends: a trajectory
  // that has ended (an escape flown, waiting to plan again) is checked there,
  // not taken as safe for having no time left (a walker walked into a vehicle
  // holding at the end of its escape; corridor, 'Take off. Fly forward 4 m.
  // Land.', seed 20).
  const double t_end = params_.check_past_end
                           ? t_now + params_.check_horizon_s
                           : std::min(trajectory_.endTime(), t_now + params_.check_horizon_s);
  const auto& map = perception_.localMap();
  const perception::Predictor& predictor = perception_.predictor();
  const auto moving = params_.static_baseline ? std::vector<const perception::Track*>{}
                                              : perception_.dynamicTracks();
  for (double t = t_now; t <= t_end + 1e-9; t += 0.05) {
    const Eigen::Vector3d p = trajectory_.position(std::min(t, trajectory_.endTime()));
    if (map.distance(p) < lim.radius_m) return false;
    for (const perception::Track* tr : moving) {
      const auto pred = predictor.at(*tr, t);
      if (p.z() > tr->height_m + lim.radius_m) continue;
      const double keep = 0.5 * tr->width_m + lim.radius_m +
                          predictor.params().sigma_scale * std::min(pred.sigma_m, 0.3);
      if ((p.head<2>() - pred.position_m).norm() < keep) {
        if (track_hit) *track_hit = tr->id;
        return false;
      }
    }
    if (params_.turn_back.plan_around && turn_back_.near(p, t, lim.radius_m, track_hit))
      return false;
  }
  return true;
}

bool Autopilot::pointIsSafe(double t_now, const Eigen::Vector3d& p, int* track_hit) const {
  const auto& lim = params_.planner.limits;
  const perception::Predictor& predictor = perception_.predictor();
  for (const perception::Track* tr : perception_.dynamicTracks()) {
    if (p.z() > tr->height_m + lim.radius_m) continue;
    for (double t = t_now; t <= t_now + params_.check_horizon_s + 1e-9; t += 0.1) {
      const auto pred = predictor.at(*tr, t);
      const double keep = 0.5 * tr->width_m + lim.radius_m + params_.dynamic_margin_m +
                          predictor.params().sigma_scale * std::min(pred.sigma_m, 0.3);
      if ((p.head<2>() - pred.position_m).norm() < keep) {
        if (track_hit) *track_hit = tr->id;
        return false;
      }
    }
  }
  if (!params_.turn_back.plan_around) return true;  // only looked for
  for (double t = t_now; t <= t_now + params_.check_horizon_s + 1e-9; t += 0.1)
    if (turn_back_.near(p, t, lim.radius_m + params_.dynamic_margin_m, track_hit)) return false;
  return true;
}

bool Autopilot::onTrajectory(double t, const VehicleState& state) const {
  return !trajectory_.empty() &&
         (trajectory_.position(t) - state.position_m).norm() < kOnTrajectoryM;
}

Eigen::Vector3d Autopilot::planStart(double t, const VehicleState& state) const {
  return onTrajectory(t, state) ? trajectory_.position(t) : state.position_m;
}

bool Autopilot::peopleNear(double t, const Eigen::Vector3d& p) const {
  // A person lost from view still counts until the tracker forgets them, where
  // they were going when last seen: one who stood behind the vehicle may walk
  // on after it (stops_in_way: a slow cruise was caught up from behind).
  for (const perception::Track* tr : perception_.dynamicTracks()) {
    const double at = std::min(t, tr->last_update_s + params_.watch_lost_s);
    if ((tr->positionAt(at) - p.head<2>()).norm() < params_.slow_cruise_clear_m) return true;
  }
  return false;
}

int Autopilot::forecastSegments() const {
  return static_cast<int>(
      std::ceil(params_.prediction_horizon_s / params_.planner.search.knot_interval_s));
}

bool Autopilot::replan(double t_now, const VehicleState& state,
                       const std::optional<Eigen::Vector3d>& escape) {
  const auto t0 = Clock::now();
  // Escaping, the margins beyond the vehicle's radius are given up: the way out
  // may start closer to an obstacle than a normal plan would go.
  planning::PlannerParams P = params_.planner;
  if (escape) P.limits.static_margin_m = 0.0;
  // The speed asked for is the cruise's, kept while nobody has walked near for
  // slow_cruise_hold_s: among people the planner uses what the vehicle has to
  // keep out of their way.
  double slow = 1.0;  // the cruise speed asked for, over the vehicle's
  if (peopleNear(t_now, state.position_m)) people_near_s_ = t_now;
  if (speed_limit_mps_ > 0.0 && !escape) {
    if (t_now - people_near_s_ > params_.slow_cruise_hold_s) {
      P.limits.max_speed_mps = std::min(P.limits.max_speed_mps, speed_limit_mps_);
      slow = P.limits.max_speed_mps / params_.planner.limits.max_speed_mps;
    } else if (speed_raised_ == 0 && speed_limit_mps_ < P.limits.max_speed_mps)
      speed_raised_ = 1;
  }
  const double dt = P.search.knot_interval_s;
  planning::PlanningProblem pr;
  pr.start_time_s = t_now;
  // Continue the current trajectory smoothly where the vehicle follows it;
  // otherwise start from the vehicle's own state.
  Eigen::Vector3d p = state.position_m, v = state.velocity_mps, a = Eigen::Vector3d::Zero();
  if (onTrajectory(t_now, state)) {
    p = trajectory_.position(t_now);
    v = trajectory_.velocity(t_now);
    a = trajectory_.acceleration(t_now);
  }
  // Keep the start feasible for the search's per-axis limits.
  for (int k = 0; k < 3; ++k) {
    v[k] = std::clamp(v[k], -P.limits.max_speed_mps, P.limits.max_speed_mps);
    a[k] = std::clamp(a[k], -P.limits.max_accel_mps2, P.limits.max_accel_mps2);
  }
  // Possible unseen people nearby: no faster than the vehicle could stop
  // before one reached it (the way-out check below verifies the actual path).
  if (verifying() && !escape) {
    const double safe = phantoms_.safeSpeed(p.head<2>(), P.limits.radius_m, P.limits.max_accel_mps2,
                                            params_.commit_s);
    P.limits.max_speed_mps =
        std::min(P.limits.max_speed_mps, std::max(safe, params_.min_phantom_speed_mps));
    for (int k = 0; k < 3; ++k)
      v[k] = std::clamp(v[k], -P.limits.max_speed_mps, P.limits.max_speed_mps);
  }
  if (!escape) {
    const double cap = unseenSpeedCap(t_now, state);
    if (cap < P.limits.max_speed_mps) {
      P.limits.max_speed_mps = cap;
      for (int k = 0; k < 3; ++k) v[k] = std::clamp(v[k], -cap, cap);
    }
  }
  // A cruise speed asked for: the search steps at that speed
  // (SearchParams::speed_scale), and the local goal comes within what its
  // segments reach at it. (Not for the opt-in caps of possible unseen people
  // and of space not seen: they keep the search as it was measured with them.)
  double horizon = params_.horizon_m;
  if (slow < 1.0) {
    P.search.speed_scale = slow;
    horizon = std::min(horizon, planning::searchReach(P.search, P.limits));
  }
  pr.start_control_points = geometry::UniformBspline::startControlPoints(p, v, a, dt);
  pr.goal_m = escape ? *escape : localGoal(p, horizon);
  pr.map = &perception_.localMap();
  pr.bounds = geofence_;
  // The distance field where this plan can go.
  const double m = params_.map_region_margin_m;
  geometry::Aabb region{p.cwiseMin(pr.goal_m) - Eigen::Vector3d::Constant(m),
                        p.cwiseMax(pr.goal_m) + Eigen::Vector3d::Constant(m)};
  perception_.localMap().updateDistanceField(region);
  obstacles_ = forecast(t_now, forecastSegments(), p.head<2>());
  pr.obstacles = obstacles_;
  if (escape)  // escaping: the first segment is committed anyway; do not let it block every way out
    for (auto& o : pr.obstacles)
      if (!o.segment_hulls.empty()) o.segment_hulls.front().footprint.clear();
  planning::PlanResult result = planning::plan(pr, P);
  last_attempt_ = result.info;
  timings_.planning_ms += msSince(t0);
  timings_.planned = true;
  last_plan_t_ = t_now;
  if (!result) {
    last_plan_.info = result.info;
    last_plan_.status = result.status;
    return false;
  }
  if (verifying()) {
    // An escape gets away from a person seen: possible unseen ones do not
    // hold it back (its way out must still miss the map and tracked people).
    std::string why;
    if (!wayOutIsSafe(result.trajectory, t_now, &why, /*phantoms=*/!escape)) {
      refusal_ = "no way out: braking would meet " + why;
      return false;
    }
  }
  last_plan_ = std::move(result);
  trajectory_ = last_plan_.trajectory;
  return true;
}

std::vector<Event> Autopilot::step(const sensor::RgbdFrame& frame, const VehicleState& state) {
  std::vector<Event> events;
  timings_ = {};
  refusal_.clear();
  const double t = frame.stamp_s;
  auto t0 = Clock::now();
  perception_.process(frame);
  timings_.perception_ms = msSince(t0);
  if (last_frame_t_ >= 0.0 && t > last_frame_t_)
    frame_rate_hz_ = 0.9 * frame_rate_hz_ + 0.1 / (t - last_frame_t_);
  last_frame_t_ = t;
  if (frames_ % 3 == 0) relaxGoal(t, &events);
  updateRoute(state);
  updatePhantoms(t, state);
  turn_back_.update(t, perception_.dynamicTracks(), perception_.localMap(), geofence_,
                    state.position_m, params_.planner.limits.radius_m);
  updateReach(t, state);
  ++frames_;
  if (frame.intrinsics.fx > 0)
    hfov_rad_ = 2.0 * std::atan(0.5 * frame.intrinsics.width / frame.intrinsics.fx);
  updateHeading(t, state);

  for (const perception::Track* tr : perception_.movingTracks()) {
    if (!announced_tracks_.insert(tr->id).second) continue;
    Event e{EventType::kPersonDetected, t, tr->id};
    e.where = Eigen::Vector3d(tr->kf.position().x(), tr->kf.position().y(), 0.0);
    e.speed_mps = tr->kf.velocity().norm();
    events.push_back(e);
  }
  const bool turning = turningFirst(t, state);
  if (!goal_ || mode_ == Mode::kIdle || mode_ == Mode::kArrived || turning) {
    // Holding still, a person walking into the vehicle is avoided all the same:
    // when their prediction comes near where it holds, it moves out of the way.
    const Eigen::Vector3d here = reference(t).position_m;
    int hit = -1;
    if (params_.evade_when_holding && evasion_enabled_ && !params_.static_baseline &&
        !pointIsSafe(t, here, &hit) &&
        (trajectory_.empty() || t > trajectory_.endTime() - 0.5 || !trajectoryIsSafe(t, nullptr))) {
      const bool was = reflexing_;
      bool moved = evade(t, state);
      if (moved)
        reflexing_ = reflex(t, state, /*over_escape=*/true);
      else
        moved = reflexing_ = reflex(t, state);
      if (moved && !(was && reflexing_))
        events.push_back(
            {EventType::kEvading, t, hit, trajectory_.position(trajectory_.endTime())});
    }
    if (!goal_ || mode_ == Mode::kIdle) return events;
    if (turning) {
      last_plan_t_ = -1e9;  // plan as soon as the turn is done
      return events;
    }
  }

  if ((state.position_m - *goal_).norm() <= params_.goal_tolerance_m &&
      state.velocity_mps.norm() < 0.2) {
    if (mode_ != Mode::kArrived) {
      events.push_back({EventType::kGoalReached, t, -1, *goal_});
      mode_ = Mode::kArrived;
      hold_ = {*goal_, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), yaw_};
      trajectory_ = geometry::UniformBspline();
    }
    return events;
  }
  if (mode_ == Mode::kArrived) mode_ = Mode::kFlying;  // pushed away from the goal: go back

  int hit = -1;
  const bool safe = trajectoryIsSafe(t, &hit);
  const bool due = t - last_plan_t_ >= params_.replan_period_s;
  if (!trajectory_.empty() && !safe) {
    Event e{EventType::kCollisionPredicted, t, hit};
    events.push_back(e);
  }
  if (safe && !due && mode_ == Mode::kFlying) return events;

  bool planned = replan(t, state, std::nullopt);
  if (!planned) {
    planned = evade(t, state);
    if (planned && reflex(t, state, /*over_escape=*/true)) {
      if (!reflexing_)
        events.push_back(
            {EventType::kEvading, t, hit, trajectory_.position(trajectory_.endTime())});
      reflexing_ = true;
      mode_ = Mode::kFlying;
      return events;
    }
  }
  if (planned) reflexing_ = false;
  if (planned) {
    if (mode_ == Mode::kBraking)
      events.push_back({EventType::kResumed, t});
    else if (!safe && hit >= 0)
      events.push_back({EventType::kReplanned, t, hit});
    mode_ = Mode::kFlying;
  } else if (!safe || trajectory_.empty() ||
             (verifying() && !wayOutIsSafe(trajectory_, t, nullptr))) {
    // The current trajectory goes on only while its way out still checks;
    // else the reflex when braking would stay in a person's way, else braking.
    const bool was = reflexing_;
    reflexing_ = reflex(t, state);
    if (reflexing_) {
      if (!was)
        events.push_back(
            {EventType::kEvading, t, hit, trajectory_.position(trajectory_.endTime())});
      mode_ = Mode::kFlying;
    } else if (mode_ != Mode::kBraking) {
      brake(state, t);
      events.push_back({EventType::kNoSafeTrajectory, t, hit, hold_.position_m});
    }
  }
  if (speed_raised_ == 1) {
    speed_raised_ = 2;
    Event e{EventType::kSpeedRaised, t, -1, state.position_m};
    e.speed_mps = speed_limit_mps_;
    events.push_back(e);
  }
  return events;
}

}  // namespace sf::autopilot
