#include "planner_core/planning/turn_back.hpp"

#include "planner_core/geometry/convex_hull.hpp"

#include <algorithm>
#include <cmath>

namespace sf::planning {

namespace {

constexpr double kOpen = 1e18;  ///< an open top label: every label up to the front's

Eigen::Vector2d normal(const Eigen::Vector2d& u) {
  return {-u.y(), u.x()};
}

/// Where the hypothesis with label b is at time t, along the line: walking
/// back since it turned, and turned again where the way back meets a wall
/// (never past the wall ahead either).
double position(const WalkedAway& w, double b, double t) {
  double a = b - w.walked(t);
  if (a < -w.wall_behind_m) a = -2.0 * w.wall_behind_m - a;
  return std::min(a, w.wall_ahead_m);
}

}  // namespace

double WalkedAway::topLabel(double t) const {
  // Turned by now, or turned at the wall ahead when they reached it.
  return std::min(2.0 * walked(t), 2.0 * wall_ahead_m);
}

std::pair<double, double> WalkedAway::extent(double b1, double b2, double t) const {
  b2 = std::min(b2, topLabel(t));
  if (b2 < b1) return {1.0, -1.0};
  double lo = std::min(position(*this, b1, t), position(*this, b2, t));
  double hi = std::max(position(*this, b1, t), position(*this, b2, t));
  // The fold at the wall behind lies between the ends' positions on either side.
  const double fold = walked(t) - wall_behind_m;
  if (fold > b1 && fold < b2) lo = std::min(lo, -wall_behind_m);
  return {lo, hi};
}

double WalkedAway::lateral(double t, const TurnBackParams& p) const {
  return std::min(p.max_lateral_m, lateral_per_m * walked(t));
}

double WalkedAway::along(double t, const TurnBackParams& p) const {
  return p.along_per_m * walked(t);
}

bool TurnBackMemory::wallAt(const perception::LocalMap& map, const Eigen::Vector3d& p) const {
  // Seen occupied in this many frames since it was last free: a body walking
  // by (one the detector missed: the person themself) is not a wall.
  return map.isOccupied(p) && map.occupiedFrames(p) >= params_.wall_frames;
}

bool TurnBackMemory::seenFreeNow(const perception::LocalMap& map, const Eigen::Vector2d& q) {
  // A ray below a head in the last frame, within a voxel of q: no body (at
  // least 0.2 m through) stands there. The rays of one frame leave voxels
  // between them, more the farther away.
  const double r = map.params().resolution_m;
  for (const double z : {0.5, 0.8, 1.1, 1.4})
    for (int i = -1; i <= 1; ++i)
      for (int j = -1; j <= 1; ++j) {
        const Eigen::Vector3d p(q.x() + i * r, q.y() + j * r, z);
        if (map.inWindow(p) && map.framesSinceSeen(p) == 0 && map.logOdds(p) < 0.0f) return true;
      }
  return false;
}

bool TurnBackMemory::wayPast(const perception::LocalMap& map, const Eigen::Vector2d& c,
                             const Eigen::Vector2d& u, double half_width_m, double z) const {
  // A lane of their width beside the line, within detour_m of it, free of
  // walls from just before the obstacle to past a pillar's depth.
  const Eigen::Vector2d n = normal(u);
  const double step = 0.5 * map.params().resolution_m;
  for (double o = step; o <= params_.detour_m + 1e-9; o += step)
    for (const double side : {1.0, -1.0}) {
      const Eigen::Vector2d lane = c + side * o * n;
      bool free = true;
      for (double d = -0.2; free && d <= params_.pillar_depth_m + 1e-9; d += step)
        for (const double across : {-half_width_m, 0.0, half_width_m}) {
          const Eigen::Vector2d q = lane + d * u + across * n;
          if (wallAt(map, Eigen::Vector3d(q.x(), q.y(), z))) {
            free = false;
            break;
          }
        }
      if (free) return true;
    }
  return false;
}

void TurnBackMemory::ruleOut(WalkedAway& w, double t, const perception::LocalMap& map,
                             const Eigen::Vector3d& vehicle_m, double radius_m) const {
  if (w.alive.empty()) return;
  const double step = params_.sample_m;
  const double lat = w.lateral(t, params_), al = w.along(t, params_);
  const Eigen::Vector2d n = normal(w.u);
  // Nobody on the line walked into the vehicle (below their heads): not
  // where it is now.
  const Eigen::Vector2d rel = vehicle_m.head<2>() - w.p0;
  const bool on_line =
      vehicle_m.z() < w.height_m + radius_m && std::abs(rel.dot(n)) < w.half_width_m + radius_m;
  const double at_vehicle = rel.dot(w.u), reach = w.half_width_m + radius_m;
  // What the camera saw free, on a grid along the line over every position a
  // label can have now (with the spread along it).
  double lo = 1e18, hi = -1e18;
  for (const auto& [b1, b2] : w.alive) {
    const auto [a1, a2] = w.extent(b1, b2, t);
    if (a1 > a2) continue;
    lo = std::min(lo, a1 - al);
    hi = std::max(hi, a2 + al);
  }
  if (lo > hi) return;
  const int cells = static_cast<int>(std::ceil((hi - lo) / step)) + 1;
  std::vector<char> free(static_cast<std::size_t>(cells), 0);
  bool any = false;
  for (int k = 0; k < cells; ++k) {
    const Eigen::Vector2d c = w.p0 + w.u * (lo + k * step);
    bool all = true;
    // Across the line as far as they may have strayed from it.
    for (double o = -lat; all && o <= lat + 1e-9; o += std::max(0.25, lat > 0 ? lat / 2 : 1.0))
      all = seenFreeNow(map, c + n * o);
    free[static_cast<std::size_t>(k)] = all ? 1 : 0;
    any = any || all;
  }
  if (!any && !on_line) return;
  auto freeAround = [&](double a) {
    if (on_line && std::abs(a - at_vehicle) < reach) return true;
    const int k0 = std::max(0, static_cast<int>(std::floor((a - al - lo) / step)));
    const int k1 = std::min(cells - 1, static_cast<int>(std::ceil((a + al - lo) / step)));
    for (int k = k0; k <= k1; ++k)
      if (!free[static_cast<std::size_t>(k)]) return false;
    return k0 <= k1;
  };
  // Labels whose place (and spread) was seen free are gone.
  std::vector<std::pair<double, double>> next;
  const double top = w.topLabel(t);
  for (const auto& [b1, b2] : w.alive) {
    const double end = std::min(b2, top);
    if (end < b1) {  // none of them exists yet
      next.emplace_back(b1, b2);
      continue;
    }
    const int samples = static_cast<int>(std::ceil((end - b1) / step));
    double start = b1;
    bool open = false;  // a run of labels still possible, from `start`
    for (int k = 0; k <= samples; ++k) {
      const double b = std::min(b1 + k * step, end);
      const bool gone = freeAround(position(w, b, t));
      if (!gone && !open) {
        start = std::max(b1, b - 0.5 * step);
        open = true;
      } else if (gone && open) {
        next.emplace_back(start, std::max(start, b - 0.5 * step));
        open = false;
      }
    }
    // Above the top are those who have not turned yet: at the front now. They
    // stay possible with it, and go when it was seen free.
    if (open) next.emplace_back(start, std::max(end, b2));
  }
  w.alive = std::move(next);
}

void TurnBackMemory::update(double t, const std::vector<const perception::Track*>& tracks,
                            const perception::LocalMap& map, const geometry::Aabb& geofence,
                            const Eigen::Vector3d& vehicle_m, double radius_m) {
  if (!params_.enabled) {
    clear();
    return;
  }
  std::erase_if(people_, [&](const WalkedAway& w) { return t - w.t0_s > params_.forget_after_s; });
  // Found again: their own track measured again, or a moving person measured
  // on one of their hypotheses.
  for (const perception::Track* tr : tracks) {
    if (tr->status != perception::TrackStatus::kConfirmed || tr->last_update_s < t - 0.1) continue;
    const Eigen::Vector2d at = tr->kf.position(), v = tr->kf.velocity();
    std::erase_if(people_, [&](const WalkedAway& w) {
      if (w.track_id == tr->id) return true;
      // A track that already was one while they were measured is someone
      // else: two people crossing each other's lines, each walking the way
      // the other's hypotheses would back.
      if (tr->created_s <= w.t0_s) return false;
      if (!tr->isMoving() || distance(w, at, t) >= params_.found_m) return false;
      // Walking as one of the hypotheses there would: back the way they came,
      // or on at the front (someone else crossing their line is not them).
      const double along = v.dot(w.u);
      if (along < -0.5 * v.norm()) return true;
      const double front = std::min(w.walked(t), w.wall_ahead_m);
      return along > 0.5 * v.norm() && !w.alive.empty() && w.alive.back().second >= kOpen &&
             std::abs((at - w.p0).dot(w.u) - front) <
                 params_.found_m + w.half_width_m + w.along(t, params_);
    });
  }
  // How each person tracked now was last seen walking (a track reset by a
  // jump of its measurement, as at the edge of the view, restarts at rest).
  std::erase_if(walking_, [&](const auto& kv) {
    return std::none_of(tracks.begin(), tracks.end(),
                        [&](const perception::Track* tr) { return tr->id == kv.first; });
  });
  for (const perception::Track* tr : tracks) {
    const Eigen::Vector2d v = tr->kf.velocity();
    if (tr->status != perception::TrackStatus::kConfirmed || !tr->isMoving() ||
        tr->mostlyThroughStructure() || v.norm() < params_.min_speed_mps ||
        tr->last_update_s < t - 0.1)
      continue;
    WalkedAway w;
    w.track_id = tr->id;
    w.p0 = tr->kf.position();
    w.speed_mps = v.norm();
    w.u = v / w.speed_mps;
    w.t0_s = tr->last_update_s;
    w.half_width_m = 0.5 * tr->width_m;
    w.height_m = tr->height_m;
    const Eigen::Vector2d across(-w.u.y(), w.u.x());
    const double sigma_across = std::sqrt(
        std::max(0.0, across.dot(tr->kf.covariance().bottomRightCorner<2, 2>() * across)));
    w.lateral_per_m = std::clamp(2.0 * sigma_across / w.speed_mps, params_.min_lateral_per_m,
                                 params_.max_lateral_per_m);
    w.alive = {{0.0, kOpen}};
    walking_[tr->id] = w;
  }
  // Newly lost, seen walking somewhere shortly before.
  for (const perception::Track* tr : tracks) {
    if (tr->status != perception::TrackStatus::kLost) continue;
    const auto it = walking_.find(tr->id);
    if (it == walking_.end() || tr->last_update_s - it->second.t0_s > params_.walked_within_s)
      continue;
    people_.push_back(it->second);
    walking_.erase(it);
  }
  // The walls that turn them (the map may have seen more of them since),
  // then what the camera saw free.
  for (WalkedAway& w : people_) {
    const double reach = w.speed_mps * params_.forget_after_s + 1.0;
    const double z = std::min(1.0, 0.5 * w.height_m);
    const Eigen::Vector2d n = normal(w.u);
    for (const double dir : {1.0, -1.0}) {
      double& wall = dir > 0 ? w.wall_ahead_m : w.wall_behind_m;
      for (double s = 0.0; s <= std::min(reach, wall); s += 0.1) {
        const Eigen::Vector2d c = w.p0 + dir * s * w.u;
        const double h = w.half_width_m;
        bool hit = c.x() < geofence.min.x() + h || c.x() > geofence.max.x() - h ||
                   c.y() < geofence.min.y() + h || c.y() > geofence.max.y() - h;
        bool body = false;
        for (const Eigen::Vector2d& o : {Eigen::Vector2d(0, 0), Eigen::Vector2d(h * w.u * dir),
                                         Eigen::Vector2d(h * n), Eigen::Vector2d(-h * n)})
          body = body || wallAt(map, Eigen::Vector3d(c.x() + o.x(), c.y() + o.y(), z));
        // A pillar is walked round, not turned at: only what leaves no way
        // past it close beside their line turns them.
        if (body && !hit) hit = !wayPast(map, c, dir * w.u, h, z);
        if (hit) {
          wall = s;
          break;
        }
      }
    }
    ruleOut(w, t, map, vehicle_m, radius_m);
  }
  std::erase_if(people_, [](const WalkedAway& w) { return w.alive.empty(); });
}

std::vector<MovingObstacle> TurnBackMemory::obstacles(double t0, int segments, double dt,
                                                      double grow_m) const {
  std::vector<MovingObstacle> out;
  for (const WalkedAway& w : people_) {
    const Eigen::Vector2d n = normal(w.u);
    for (const auto& [b1, b2] : w.alive) {
      MovingObstacle o;
      o.track_id = w.track_id;
      o.segment_hulls.reserve(static_cast<std::size_t>(segments));
      for (int j = 0; j < segments; ++j) {
        perception::PredictedHull h;
        h.t0_s = t0 + j * dt;
        h.t1_s = t0 + (j + 1) * dt;
        h.z_min_m = 0.0;
        h.z_max_m = w.height_m + grow_m;
        const auto [p1, q1] = w.extent(b1, b2, h.t0_s);
        const auto [p2, q2] = w.extent(b1, b2, h.t1_s);
        double lo = 1e18, hi = -1e18;
        if (p1 <= q1) lo = p1, hi = q1;
        if (p2 <= q2) lo = std::min(lo, p2), hi = std::max(hi, q2);
        if (lo <= hi) {
          const double ea = w.half_width_m + w.along(h.t1_s, params_) + grow_m;
          const double el = w.half_width_m + w.lateral(h.t1_s, params_) + grow_m;
          const Eigen::Vector2d a = w.p0 + w.u * (lo - ea), b = w.p0 + w.u * (hi + ea);
          h.footprint = geometry::convexHull({a - el * n, b - el * n, b + el * n, a + el * n});
        }
        o.segment_hulls.push_back(std::move(h));
      }
      out.push_back(std::move(o));
    }
  }
  return out;
}

double TurnBackMemory::distance(const WalkedAway& w, const Eigen::Vector2d& p, double t) const {
  const Eigen::Vector2d rel = p - w.p0;
  const double a = rel.dot(w.u), l = std::abs(rel.dot(normal(w.u)));
  const double ea = w.half_width_m + w.along(t, params_);
  const double el = w.half_width_m + w.lateral(t, params_);
  double best = 1e18;
  for (const auto& [b1, b2] : w.alive) {
    const auto [a1, a2] = w.extent(b1, b2, t);
    if (a1 > a2) continue;
    const double da = std::max({0.0, a1 - ea - a, a - a2 - ea});
    best = std::min(best, std::hypot(da, std::max(0.0, l - el)));
  }
  return best;
}

std::optional<std::pair<Eigen::Vector2d, double>> TurnBackMemory::nearest(const Eigen::Vector2d& p,
                                                                          double t) const {
  std::optional<std::pair<Eigen::Vector2d, double>> best;
  for (const WalkedAway& w : people_) {
    const double a = (p - w.p0).dot(w.u);
    for (const auto& [b1, b2] : w.alive) {
      const auto [a1, a2] = w.extent(b1, b2, t);
      if (a1 > a2) continue;
      const Eigen::Vector2d q = w.p0 + w.u * std::clamp(a, a1, a2);
      const double d = std::max(0.0, (q - p).norm() - w.half_width_m - w.lateral(t, params_));
      if (!best || d < best->second) best = std::make_pair(q, d);
    }
  }
  return best;
}

bool TurnBackMemory::near(const Eigen::Vector3d& p, double t, double keep_m, int* track_id) const {
  for (const WalkedAway& w : people_) {
    if (p.z() > w.height_m + keep_m || distance(w, p.head<2>(), t) >= keep_m) continue;
    if (track_id) *track_id = w.track_id;
    return true;
  }
  return false;
}

}  // namespace sf::planning
