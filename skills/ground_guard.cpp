#include "skills/ground_guard.hpp"

#include "skills/feedback.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sf::skills {

namespace {

bool counts(const perception::Track& tr, double t, const GroundParams& p) {
  if (tr.class_id != perception::kClassPerson) return false;
  switch (tr.status) {
    case perception::TrackStatus::kConfirmed:
      return true;
    case perception::TrackStatus::kLost:
      return t - tr.last_update_s <= p.lost_track_s;
    case perception::TrackStatus::kTentative:
      return tr.hits >= 2;
  }
  return false;
}

/// Where a counted track is predicted at t + tau, and how far around it the
/// column must stay clear.
struct Reach {
  Eigen::Vector2d at;
  double keep;
};
Reach reachOf(const perception::Track& tr, double t, double tau, const GroundParams& p) {
  const double age = std::max(0.0, t - tr.last_update_s);
  const double body = p.clear_radius_m + 0.5 * tr.width_m;
  if (tr.status == perception::TrackStatus::kTentative)
    return {tr.kf.position(), body + p.tentative_growth_mps * (tau + age)};
  return {tr.positionAt(t + tau), body + p.sigma_growth_mps * (tau + age)};
}

double segmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 1e-12 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + s * ab)).norm();
}

/// The smallest margin by which people's predictions over the horizon miss the
/// column at `xy` (negative: they enter it).
double peopleMargin(const Eigen::Vector2d& xy, const std::vector<perception::Track>& tracks,
                    double t, double horizon, const GroundParams& p) {
  double margin = 1e9;
  for (const perception::Track& tr : tracks) {
    if (!counts(tr, t, p)) continue;
    for (double tau = 0.0; tau <= horizon + 1e-9; tau += 0.1) {
      const Reach r = reachOf(tr, t, tau, p);
      margin = std::min(margin, (r.at - xy).norm() - r.keep);
    }
  }
  return margin;
}

/// The first point at least 0.5 m back from an end of a polyline, else its other end.
Eigen::Vector2d pointBack(const std::vector<Eigen::Vector2d>& pts, bool from_front) {
  const Eigen::Vector2d& end = from_front ? pts.front() : pts.back();
  for (std::size_t k = 1; k < pts.size(); ++k) {
    const Eigen::Vector2d& q = from_front ? pts[k] : pts[pts.size() - 1 - k];
    if ((q - end).norm() >= 0.5) return q;
  }
  return from_front ? pts.back() : pts.front();
}

}  // namespace

std::optional<ColumnThreat> columnThreat(const Eigen::Vector2d& xy,
                                         const std::vector<perception::Track>& tracks, double t,
                                         double horizon, const GroundParams& p) {
  std::optional<ColumnThreat> first;
  for (const perception::Track& tr : tracks) {
    if (!counts(tr, t, p)) continue;
    for (double tau = 0.0; tau <= horizon + 1e-9; tau += 0.1) {
      const Reach r = reachOf(tr, t, tau, p);
      if ((r.at - xy).norm() >= r.keep) continue;
      if (!first || tau < first->in_s) {
        const Eigen::Vector2d now = reachOf(tr, t, 0.0, p).at;
        first = ColumnThreat{tr.id, now, (now - xy).norm(), tau};
      }
      break;
    }
  }
  return first;
}

bool columnIsFree(const Eigen::Vector2d& xy, double top_z, double r,
                  const perception::LocalMap& map) {
  const double res = map.params().resolution_m;
  const int n = static_cast<int>(std::ceil(r / res));
  // From just above the floor (the floor itself is occupied) to the flight height.
  for (double z = map.sliceFloorM() + 0.5 * res; z <= top_z + 1e-9; z += res)
    for (int i = -n; i <= n; ++i)
      for (int j = -n; j <= n; ++j) {
        const Eigen::Vector2d d(i * res, j * res);
        if (d.norm() > r) continue;
        if (map.isOccupied(Eigen::Vector3d(xy.x() + d.x(), xy.y() + d.y(), z))) return false;
      }
  return true;
}

double walkwayDistance(const Eigen::Vector2d& xy, const std::vector<Walkway>& walkways,
                       double extend) {
  double best = 1e9;
  for (const Walkway& w : walkways) {
    const auto& pts = w.points;
    if (pts.empty()) continue;
    best = std::min(best, (pts.front() - xy).norm());
    for (std::size_t i = 1; i < pts.size(); ++i)
      best = std::min(best, segmentDistance(xy, pts[i - 1], pts[i]));
    if (pts.size() < 2 || extend <= 0.0) continue;
    // On past each end, along the direction of its last half metre.
    auto onPast = [&](const Eigen::Vector2d& end, const Eigen::Vector2d& before) {
      const Eigen::Vector2d d = end - before;
      if (d.norm() > 0.1)
        best = std::min(best, segmentDistance(xy, end, end + extend * d.normalized()));
    };
    onPast(pts.front(), pointBack(pts, true));
    onPast(pts.back(), pointBack(pts, false));
  }
  return best;
}

std::vector<Walkway> extendToWalls(std::vector<Walkway> walkways, const perception::LocalMap& map,
                                   const geometry::Aabb& fence, double max_m) {
  const double step = map.params().resolution_m;
  // Where the way goes on to: until a wall at a walker's knees or chest.
  auto onTo = [&](const Eigen::Vector2d& end, const Eigen::Vector2d& before) {
    const Eigen::Vector2d d = end - before;
    if (d.norm() < 0.1) return end;
    const Eigen::Vector2d u = d.normalized();
    Eigen::Vector2d last = end;
    for (double s = step; s <= max_m + 1e-9; s += step) {
      const Eigen::Vector2d q = end + s * u;
      if (q.x() < fence.min.x() || q.x() > fence.max.x() || q.y() < fence.min.y() ||
          q.y() > fence.max.y())
        break;
      if (map.isOccupied(Eigen::Vector3d(q.x(), q.y(), 0.5)) ||
          map.isOccupied(Eigen::Vector3d(q.x(), q.y(), 1.2)))
        break;
      last = q;
    }
    return last;
  };
  for (Walkway& w : walkways) {
    auto& pts = w.points;
    if (pts.size() < 2) continue;
    const Eigen::Vector2d front = onTo(pts.front(), pointBack(pts, true));
    const Eigen::Vector2d back = onTo(pts.back(), pointBack(pts, false));
    if ((front - pts.front()).norm() > 1e-9) pts.insert(pts.begin(), front);
    if ((back - pts.back()).norm() > 1e-9) pts.push_back(back);
  }
  return walkways;
}

TouchdownChoice chooseTouchdown(const TouchdownQuery& query,
                                const std::vector<perception::Track>& tracks,
                                const std::vector<Walkway>& walkways,
                                const perception::LocalMap& map, const GroundParams& p) {
  const double t = query.t_s;
  const double from_z = query.here.z();
  const Eigen::Vector2d from = query.here.head<2>();
  const geometry::Aabb& fence = query.geofence;
  // Why a point is not clear, in words; empty when it is. `arrive_s`: when the
  // vehicle would be above it. A point moved to keeps farther from walls, and
  // from the geofence's edge (often a wall not seen yet).
  auto problem = [&](const Eigen::Vector2d& xy, double arrive_s, bool moved) -> std::string {
    const double fm = std::max(query.fence_margin_m, moved ? p.static_clear_m : p.fence_clear_m);
    if (xy.x() < fence.min.x() + fm || xy.x() > fence.max.x() - fm || xy.y() < fence.min.y() + fm ||
        xy.y() > fence.max.y() - fm)
      return fence.contains(Eigen::Vector3d(xy.x(), xy.y(), 0.5 * (fence.min.z() + fence.max.z())))
                 ? "it is too close to the edge of the geofence"
                 : "it is outside the geofence";
    if (const auto threat =
            columnThreat(xy, tracks, t, arrive_s + query.descent_s + p.land_watch_s, p))
      return threat->in_s < 0.05
                 ? "a person is " + fixed(threat->distance_m, 1) + " m from it"
                 : "a person " + fixed(threat->distance_m, 1) + " m away is predicted there in " +
                       fixed(threat->in_s, 1) + " s";
    if (walkwayDistance(xy, walkways, p.walkway_extend_m) < p.walkway_clear_m)
      return "people were seen walking across it";
    if (!columnIsFree(xy, from_z, moved ? p.static_clear_m : p.column_clear_m, map))
      return "it is too close to a wall or an object";
    return "";
  };
  // Whether the straight way there meets anyone's prediction on the way.
  auto wayIsClear = [&](const Eigen::Vector2d& xy) {
    const double len = (xy - from).norm();
    for (double s = 0.0; s <= len + 1e-9; s += 0.2) {
      const Eigen::Vector2d q = from + (len > 1e-9 ? s / len : 0.0) * (xy - from);
      const double tau = s / p.approach_speed_mps;
      for (const perception::Track& tr : tracks) {
        if (!counts(tr, t, p)) continue;
        const Reach r = reachOf(tr, t, tau, p);
        if ((r.at - q).norm() < r.keep) return false;
      }
    }
    return true;
  };
  TouchdownChoice out;
  const double wanted_s = (query.wanted - from).norm() / p.approach_speed_mps;
  out.why_not_wanted = problem(query.wanted, wanted_s, /*moved=*/false);
  if (out.why_not_wanted.empty() && wayIsClear(query.wanted)) {
    out.point = query.wanted;
    return out;
  }
  if (out.why_not_wanted.empty()) out.why_not_wanted = "the way there crosses a person's path";
  // Rings around the wanted point; the clear one nearest to the vehicle (to a
  // quarter metre), then the one farthest from people and their ways.
  double best_near = 1e18, best_margin = -1e18;
  for (double r = p.land_search_step_m; r <= p.land_search_radius_m + 1e-9;
       r += p.land_search_step_m) {
    const int n = std::max(8, static_cast<int>(std::ceil(2 * std::numbers::pi * r / 0.3)));
    for (int k = 0; k < n; ++k) {
      const double a = 2 * std::numbers::pi * k / n;
      const Eigen::Vector2d xy = query.wanted + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      if ((xy - query.asked).norm() > p.land_search_radius_m + 1e-9) continue;
      const double dist = (xy - from).norm();
      const double near = std::round(dist / 0.25);
      if (near > best_near) continue;
      const double horizon = dist / p.approach_speed_mps + query.descent_s + p.land_watch_s;
      const double m =
          std::min(peopleMargin(xy, tracks, t, horizon, p),
                   walkwayDistance(xy, walkways, p.walkway_extend_m) - p.walkway_clear_m);
      if (near == best_near && m <= best_margin) continue;
      if (!problem(xy, dist / p.approach_speed_mps, /*moved=*/true).empty() || !wayIsClear(xy))
        continue;
      best_near = near;
      best_margin = m;
      out.point = xy;
    }
  }
  return out;
}

std::optional<Eigen::Vector2d> refuge(const TouchdownQuery& q,
                                      const std::vector<perception::Track>& tracks,
                                      const std::vector<Walkway>& walkways,
                                      const perception::LocalMap& map, double horizon,
                                      const GroundParams& p, double min_gain_m) {
  const Eigen::Vector2d from = q.here.head<2>();
  const double fm = std::max(q.fence_margin_m, p.static_clear_m);
  auto margin = [&](const Eigen::Vector2d& xy) {
    return std::min(peopleMargin(xy, tracks, q.t_s, horizon, p),
                    walkwayDistance(xy, walkways, p.walkway_extend_m) - p.walkway_clear_m);
  };
  const double here = margin(from);
  std::optional<Eigen::Vector2d> best;
  double best_margin = here + min_gain_m;
  for (double r = p.land_search_step_m; r <= p.land_search_radius_m + 1e-9;
       r += p.land_search_step_m) {
    const int n = std::max(8, static_cast<int>(std::ceil(2 * std::numbers::pi * r / 0.3)));
    for (int k = 0; k < n; ++k) {
      const double a = 2 * std::numbers::pi * k / n;
      const Eigen::Vector2d xy = from + r * Eigen::Vector2d(std::cos(a), std::sin(a));
      if (xy.x() < q.geofence.min.x() + fm || xy.x() > q.geofence.max.x() - fm ||
          xy.y() < q.geofence.min.y() + fm || xy.y() > q.geofence.max.y() - fm)
        continue;
      // Farther points must be better by what getting there costs.
      const double m = margin(xy) - 0.2 * r;
      if (m <= best_margin || !columnIsFree(xy, q.here.z(), p.static_clear_m, map)) continue;
      best_margin = m;
      best = xy;
    }
  }
  return best;
}

}  // namespace sf::skills
