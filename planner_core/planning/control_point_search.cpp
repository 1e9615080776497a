#include "planner_core/planning/control_point_search.hpp"

#include "planner_core/planning/segment_checks.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <queue>
#include <vector>

namespace sf::planning {

const char* to_string(SearchStatus s) {
  switch (s) {
    case SearchStatus::kReachedGoal:
      return "reached goal";
    case SearchStatus::kNoPath:
      return "no path";
    case SearchStatus::kBudgetExhausted:
      return "budget exhausted";
    case SearchStatus::kStartBlocked:
      return "start blocked";
  }
  return "?";
}

bool segmentIsSafe(const std::vector<Eigen::Vector3d>& q, int j, const PlanningProblem& problem,
                   const VehicleLimits& limits) {
  const Eigen::Vector3d* seg = q.data() + j;
  if (!segmentClearOfMap(seg, *problem.map, limits.radius_m + limits.static_margin_m)) return false;
  for (const auto& o : problem.obstacles) {
    if (j >= static_cast<int>(o.segment_hulls.size()) ||
        o.segment_hulls[static_cast<std::size_t>(j)].footprint.empty())
      continue;
    if (!segmentSeparated(seg, o.segment_hulls[static_cast<std::size_t>(j)])) return false;
  }
  return true;
}

namespace {

struct Node {
  Eigen::Vector3d q;  ///< this node's control point
  Eigen::Vector3d v;  ///< velocity control point into it: (q - q_parent) / dt
  int parent = -1;
  int depth = 0;  ///< index of q in the control-point list
  double g = 0.0;
};

/// The closed set: keys of 48 bits (never the empty marker), open addressing
/// with linear probing. A set like std::unordered_set, without a node per key
/// (the search asks it 17 times per expansion).
class KeySet {
 public:
  KeySet() : slots_(1u << 12, kEmpty) {}
  bool contains(long long k) const {
    for (std::size_t i = slot(k);; i = (i + 1) & mask()) {
      if (slots_[i] == k) return true;
      if (slots_[i] == kEmpty) return false;
    }
  }
  /// False when k was in already.
  bool insert(long long k) {
    if (2 * (size_ + 1) > slots_.size()) grow();
    for (std::size_t i = slot(k);; i = (i + 1) & mask()) {
      if (slots_[i] == k) return false;
      if (slots_[i] == kEmpty) {
        slots_[i] = k;
        ++size_;
        return true;
      }
    }
  }

 private:
  static constexpr long long kEmpty = -1;
  std::size_t mask() const { return slots_.size() - 1; }
  std::size_t slot(long long k) const {
    return static_cast<std::size_t>((static_cast<unsigned long long>(k) * 0x9E3779B97F4A7C15ull) >>
                                    32) &
           mask();
  }
  void grow() {
    std::vector<long long> old(slots_.size() * 2, kEmpty);
    old.swap(slots_);
    size_ = 0;
    for (const long long k : old)
      if (k != kEmpty) insert(k);
  }
  std::vector<long long> slots_;
  std::size_t size_ = 0;
};

struct Open {
  double f;
  int node;
  bool operator<(const Open& o) const { return f > o.f; }  // min-heap
};

// The control points of the chain ending at node i.
std::vector<Eigen::Vector3d> chain(const std::vector<Node>& nodes, int i) {
  std::vector<Eigen::Vector3d> out;
  for (; i >= 0; i = nodes[static_cast<std::size_t>(i)].parent)
    out.push_back(nodes[static_cast<std::size_t>(i)].q);
  return {out.rbegin(), out.rend()};
}

bool inBounds(const Eigen::Vector3d& p, const PlanningProblem& pr, const VehicleLimits& lim) {
  return p.z() <= lim.max_altitude_m && p.x() >= pr.bounds.min.x() + lim.radius_m &&
         p.x() <= pr.bounds.max.x() - lim.radius_m && p.y() >= pr.bounds.min.y() + lim.radius_m &&
         p.y() <= pr.bounds.max.y() - lim.radius_m;
}

/// Climbing speed at which a control point below the altitude band counts as
/// on its way up even when it no longer speeds up.
constexpr double kClimbMps = 0.2;

/// Below the minimum altitude a curve may only be on its way up into the band
/// (from a start down there: an aborted landing, a take-off handed over
/// low): no lower than `floor_z` and climbing faster than the control point
/// before, or at kClimbMps. It never flies along down there (it once skimmed
/// the floor for minutes, fleeing a walker from an aborted landing).
bool altitudeOk(const Eigen::Vector3d& q, double vz, double vz_before, double floor_z,
                const VehicleLimits& lim) {
  if (q.z() >= lim.min_altitude_m) return true;
  return q.z() >= floor_z && (vz > vz_before + 1e-9 || vz >= kClimbMps);
}

}  // namespace

double searchReach(const SearchParams& P, const VehicleLimits& lim) {
  return P.finish_radius_m * std::clamp(P.speed_scale, 1e-3, 1.0) +
         0.6 * lim.max_speed_mps * P.max_segments * P.knot_interval_s;
}

SearchResult searchControlPoints(const PlanningProblem& pr, const VehicleLimits& lim,
                                 const SearchParams& P) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  SearchResult result;
  const double dt = P.knot_interval_s;
  const double vmax = lim.max_speed_mps, amax = lim.max_accel_mps2;
  // Slower than the vehicle can fly: accelerations tried and the altitude law
  // scaled with the speed; the cells too, down to a tenth (10-bit cell indices
  // wrap every 1024 cells: 20 m at 0.02 m).
  const double speed_scale = std::clamp(P.speed_scale, 1e-3, 1.0);
  const double amax_tried = amax * speed_scale;
  const double position_res = P.position_resolution_m * std::max(speed_scale, 0.1);
  const double velocity_res = P.velocity_resolution_mps * std::max(speed_scale, 0.1);
  // The ending's few control points cover less ground at a lower speed.
  const double finish_radius = P.finish_radius_m * speed_scale;

  std::vector<Node> nodes;
  nodes.reserve(static_cast<std::size_t>(P.max_expansions) * 8 + 8);
  for (int i = 0; i < 3; ++i) {
    Node n;
    n.q = pr.start_control_points[static_cast<std::size_t>(i)];
    n.v = i == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d((n.q - nodes.back().q) / dt);
    n.parent = i - 1;
    n.depth = i;
    nodes.push_back(n);
  }
  // The lowest a curve from this start may go: where a descent it starts with
  // is braked at the search's vertical acceleration (on the floor at worst).
  double floor_z = lim.min_altitude_m;
  for (const Eigen::Vector3d& q : pr.start_control_points) floor_z = std::min(floor_z, q.z());
  const double sink = std::max(0.0, -nodes[2].v.z());
  floor_z = std::max(0.0, floor_z - sink * sink / amax);
  // Accelerations to try.
  std::vector<Eigen::Vector3d> accels;
  for (int iz = -P.vertical_levels; iz <= P.vertical_levels; ++iz) {
    const double az = P.vertical_levels ? 0.5 * amax_tried * iz / P.vertical_levels : 0.0;
    accels.emplace_back(0.0, 0.0, az);
    for (int m = 1; m <= P.accel_magnitudes; ++m)
      for (int k = 0; k < P.accel_directions; ++k) {
        const double mag = amax_tried * m / P.accel_magnitudes,
                     ang = 2.0 * M_PI * k / P.accel_directions;
        accels.emplace_back(mag * std::cos(ang), mag * std::sin(ang), az);
      }
  }

  auto h = [&](const Eigen::Vector3d& q) { return (pr.goal_m - q).norm() / vmax; };
  auto key = [&](const Node& n) {
    const auto cell = [](double x, double res) {
      return static_cast<long long>(std::floor(x / res)) & 0x3FF;
    };
    long long k = 0;
    for (int a = 0; a < 3; ++a) k = (k << 10) | cell(n.q[a], position_res);
    for (int a = 0; a < 3; ++a) k = (k << 6) | (cell(n.v[a], velocity_res) & 0x3F);
    return k;
  };
  std::priority_queue<Open> open;
  KeySet closed;
  open.push({P.heuristic_weight * h(nodes[2].q), 2});

  // Each person's prism over each segment's interval, prepared once for the
  // many segments tested against it (null: no footprint).
  std::vector<std::vector<std::optional<PreparedHull>>> prisms(pr.obstacles.size());
  for (std::size_t o = 0; o < pr.obstacles.size(); ++o)
    for (const auto& hull : pr.obstacles[o].segment_hulls) {
      prisms[o].emplace_back();
      if (!hull.footprint.empty()) prisms[o].back().emplace(hull);
    }
  // Whether a segment misses every person's prism over its interval.
  auto clearOfPeople = [&](const Eigen::Vector3d* seg, int j) {
    result.deepest_people_check = std::max(result.deepest_people_check, j);
    for (const auto& hulls : prisms) {
      if (j < static_cast<int>(hulls.size()) && hulls[static_cast<std::size_t>(j)] &&
          !segmentSeparated(seg, *hulls[static_cast<std::size_t>(j)]))
        return false;
    }
    return true;
  };

  // Ends the curve at the goal from node i ("one shot"): K control points on a
  // cubic Hermite curve from the node's position and velocity to rest at the
  // goal, then three at the goal; the first K that keeps velocity, acceleration
  // and every new segment feasible wins.
  auto tryFinish = [&](int i) -> bool {
    const Node& n = nodes[static_cast<std::size_t>(i)];
    const std::vector<Eigen::Vector3d> base = chain(nodes, i);
    for (int K = 0; K <= P.max_finish_points; ++K) {
      const double T = (K + 1) * dt;
      std::vector<Eigen::Vector3d> q = base;
      for (int k = 1; k <= K; ++k) {
        const double s = static_cast<double>(k) / (K + 1), s2 = s * s, s3 = s2 * s;
        q.push_back((2 * s3 - 3 * s2 + 1) * n.q + (s3 - 2 * s2 + s) * T * n.v +
                    (-2 * s3 + 3 * s2) * pr.goal_m);
      }
      for (int k = 0; k < 3; ++k) q.push_back(pr.goal_m);
      const int first = static_cast<int>(base.size()) - 1;  // n's own point
      bool ok = true;
      for (int j = first; ok && j + 1 < static_cast<int>(q.size()); ++j) {
        const Eigen::Vector3d v =
            (q[static_cast<std::size_t>(j + 1)] - q[static_cast<std::size_t>(j)]) / dt;
        const Eigen::Vector3d v_prev =
            (q[static_cast<std::size_t>(j)] - q[static_cast<std::size_t>(j - 1)]) / dt;
        ok = v.norm() <= vmax + 1e-9 && (v - v_prev).norm() / dt <= amax + 1e-9 &&
             q[static_cast<std::size_t>(j + 1)].z() <= lim.max_altitude_m &&
             altitudeOk(q[static_cast<std::size_t>(j + 1)], v.z(), v_prev.z(), floor_z, lim);
      }
      for (int j = std::max(0, first - 2); ok && j + 3 < static_cast<int>(q.size()); ++j) {
        const Eigen::Vector3d* seg = q.data() + j;
        ok = segmentClearOfMap(seg, *pr.map, lim.radius_m + lim.static_margin_m);
        if (ok && !clearOfPeople(seg, j)) {
          ++result.people_rejections;
          ok = false;
        }
      }
      if (ok) {
        result.control_points = std::move(q);
        return true;
      }
    }
    return false;
  };

  while (!open.empty()) {
    if (result.expansions >= P.max_expansions ||
        std::chrono::duration<double>(Clock::now() - t0).count() > P.max_time_s) {
      result.status = SearchStatus::kBudgetExhausted;
      break;
    }
    const int cur = open.top().node;
    open.pop();
    if (!closed.insert(key(nodes[static_cast<std::size_t>(cur)]))) continue;
    ++result.expansions;
    if ((pr.goal_m - nodes[static_cast<std::size_t>(cur)].q).norm() <= finish_radius &&
        tryFinish(cur)) {
      result.status = SearchStatus::kReachedGoal;
      break;
    }
    if (nodes[static_cast<std::size_t>(cur)].depth + 1 - 3 >= P.max_segments) continue;
    for (const Eigen::Vector3d& a : accels) {
      const Node& n = nodes[static_cast<std::size_t>(cur)];
      Node next;
      Eigen::Vector3d acc = a;
      if (P.vertical_levels == 0) {
        // Altitude is not searched: a PD law steers it to the goal's height
        // (slowed with the speed: it settles at speed_scale times the
        // height to go, per second).
        const double az = 4.0 * speed_scale * speed_scale * (pr.goal_m.z() - n.q.z()) -
                          4.0 * speed_scale * n.v.z();
        acc.z() = std::clamp(az, -0.5 * amax_tried, 0.5 * amax_tried);
      }
      next.v = n.v + acc * dt;
      if (next.v.norm() > vmax + 1e-9) continue;
      next.q = n.q + next.v * dt;
      if (!inBounds(next.q, pr, lim) || !altitudeOk(next.q, next.v.z(), n.v.z(), floor_z, lim))
        continue;
      next.parent = cur;
      next.depth = n.depth + 1;
      // A cell already expanded is not pushed again: checked first, since it
      // is far cheaper than the segment's collision checks.
      if (closed.contains(key(next))) continue;
      // The new segment: the last four control points of the chain.
      const Node& p1 = nodes[static_cast<std::size_t>(n.parent)];
      const Node& p2 = nodes[static_cast<std::size_t>(p1.parent)];
      const std::array<Eigen::Vector3d, 4> seg = {p2.q, p1.q, n.q, next.q};
      if (!segmentClearOfMap(seg.data(), *pr.map, lim.radius_m + lim.static_margin_m)) continue;
      if (!clearOfPeople(seg.data(), next.depth - 3)) {
        ++result.people_rejections;
        continue;
      }
      next.g = n.g + dt + P.accel_weight * acc.squaredNorm() * dt;
      nodes.push_back(next);
      open.push({next.g + P.heuristic_weight * h(next.q), static_cast<int>(nodes.size()) - 1});
    }
  }
  if (result.status != SearchStatus::kReachedGoal &&
      result.status != SearchStatus::kBudgetExhausted)
    result.status = SearchStatus::kNoPath;
  result.time_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return result;
}

}  // namespace sf::planning
