#include "skills/scene_memory.hpp"

#include "planner_core/perception/hungarian.hpp"

#include <algorithm>
#include <functional>

namespace sf::skills {
namespace {

/// One object seen as `first` and later as `last`: as last seen, since first seen.
SeenObject continued(const SeenObject& first, const SeenObject& last) {
  SeenObject o = last;
  o.track_id = first.track_id;
  o.first_seen_s = first.first_seen_s;
  o.first_position_m = first.first_position_m;
  o.first_velocity_mps = first.first_velocity_mps;
  return o;
}

}  // namespace

void SceneMemory::update(const std::vector<perception::Track>& tracks, double t_s) {
  std::erase_if(glimpses_,
                [&](const SeenObject& o) { return t_s - o.last_seen_s > glimpse_keep_s; });
  for (const perception::Track& tr : tracks) {
    // Only tracks measured this frame: lost ones are where a person was
    // predicted to be, not where they were seen.
    if (t_s - tr.last_update_s > 0.2) continue;
    // A track measured mostly through a pillar or a wall is that structure.
    if (tr.mostlyThroughStructure()) continue;
    const bool confirmed = tr.status == perception::TrackStatus::kConfirmed;
    const bool glimpse = tr.status == perception::TrackStatus::kTentative && tr.isMoving() &&
                         tr.hits >= glimpse_hits;
    if (!confirmed && !glimpse) continue;
    auto byId = [&](const SeenObject& o) { return o.track_id == tr.id; };
    // Tentative again after a reset: it was seen, and stays as it was.
    if (!confirmed && std::any_of(objects_.begin(), objects_.end(), byId)) continue;
    if (confirmed) std::erase_if(glimpses_, byId);  // no longer a glimpse: seen
    std::vector<SeenObject>& into = confirmed ? objects_ : glimpses_;
    auto it = std::find_if(into.begin(), into.end(), byId);
    if (it == into.end()) {
      SeenObject o;
      o.track_id = tr.id;
      o.class_id = tr.class_id;
      o.position_m = o.first_position_m = tr.kf.position();
      o.velocity_mps = o.first_velocity_mps = tr.kf.velocity();
      o.first_seen_s = o.last_seen_s = t_s;
      into.push_back(std::move(o));
      it = into.end() - 1;
    }
    it->position_m = tr.kf.position();
    it->velocity_mps = tr.kf.velocity();
    auto& trail = it->trail;
    if (trail.size() < 2 || (trail[trail.size() - 2] - it->position_m).norm() >= trail_step_m)
      trail.push_back(it->position_m);
    else
      trail.back() = it->position_m;
    if (trail.size() > kTrailPoints) trail.erase(trail.begin());
    it->last_seen_s = t_s;
    it->moving = tr.isMoving();
  }
}

std::vector<SeenObject> SceneMemory::seenBetween(int class_id, double t0, double t1) const {
  return chained(class_id, t0, t1, true);
}

int SceneMemory::mostBetween(int class_id, double t0, double t1) const {
  return static_cast<int>(everyoneBetween(class_id, t0, t1).size());
}

std::vector<SeenObject> SceneMemory::everyoneBetween(int class_id, double t0, double t1) const {
  return chained(class_id, t0, t1, false);
}

std::vector<SeenObject> SceneMemory::chained(int class_id, double t0, double t1,
                                             bool rejoin) const {
  std::vector<SeenObject> in;
  for (const auto& o : objects_)
    if (o.class_id == class_id && o.last_seen_s >= t0 && o.first_seen_s <= t1) in.push_back(o);
  std::sort(in.begin(), in.end(), [](const SeenObject& a, const SeenObject& b) {
    return a.first_seen_s < b.first_seen_s;
  });
  // Greedy chaining: a track that starts after another ended, near where the
  // first object's velocity would have taken it in the gap, continues it.
  std::vector<SeenObject> out;
  for (const auto& o : in) {
    // The earlier object it continues, of those it may: the one it is least
    // off (three walking abreast are three, each on its own line).
    SeenObject* best = nullptr;
    double best_miss = 1e9;
    for (auto& p : out) {
      const double gap = o.first_seen_s - p.last_seen_s;
      // Where p was (or would have been) when o was first seen; o is compared
      // where it started, not where it ended up. Seen at the same time, from
      // whichever of p's ends is nearer in time: a walk's last velocity
      // taken back over seconds puts p where it never was (0.1 m/s across
      // over 5 s put the middle one of three abreast on the spot where the
      // one beside them had started: two people counted).
      const double since_first = o.first_seen_s - p.first_seen_s;
      const Eigen::Vector2d predicted =
          gap < 0 && std::abs(since_first) < -gap
              ? Eigen::Vector2d(p.first_position_m + p.first_velocity_mps * since_first)
              : Eigen::Vector2d(p.position_m + p.velocity_mps * gap);
      const double apart = (o.first_position_m - predicted).norm();
      // Seen at the same time, two tracks are two objects unless they started on
      // the same spot (a second track for one person: nobody stands inside another).
      bool same = gap < 0 ? apart <= same_spot_m
                          : apart <= same_place_m + spread_mps * gap && gap < short_gap_s;
      double miss = apart;
      if (!same && gap >= 0 && gap < short_gap_s) {
        // Turned back (or round a corner): it starts within a walk's reach of
        // where p was last seen, at the pace either was seen going, and, as
        // first seen (it may have turned again since), walks away from there
        // (turned soon, came back past it) or comes back toward it along p's
        // way, the other way round (walked on, turned, not back yet).
        const Eigen::Vector2d d = o.first_position_m - p.position_m;
        const Eigen::Vector2d& w = o.first_velocity_mps;
        const Eigen::Vector2d& u = p.velocity_mps;
        const double v = w.norm(), pv = u.norm();
        const double pace = std::clamp(std::max(pv, v), turn_walk_mps, max_walk_mps);
        const bool away = d.norm() < same_place_m || (v > 0.3 && d.dot(w) > 0.5 * d.norm() * v);
        // How far off p's line it starts (what walking does not explain).
        const Eigen::Vector2d along = pv > 0.3 ? Eigen::Vector2d(u / pv) : Eigen::Vector2d::Zero();
        const double lateral =
            pv > 0.3 ? std::abs(d.x() * along.y() - d.y() * along.x()) : d.norm();
        const bool back = pv > 0.3 && v > 0.3 && w.dot(u) < -0.5 * v * pv && d.dot(along) >= 0.0 &&
                          lateral <= same_place_m;
        same = d.norm() <= same_place_m + pace * gap && (away || back);
        miss = lateral;
      }
      if (same && miss < best_miss) {
        best = &p;
        best_miss = miss;
      }
    }
    if (!best) {
      out.push_back(o);
      continue;
    }
    if (o.last_seen_s >= best->last_seen_s) *best = continued(*best, o);
  }
  if (!rejoin) return out;
  // Seen again after a while (short_gap_s or more: long enough to have walked to
  // the end of their way and back): a later object that starts where an earlier
  // one could have walked to, at the pace either was seen walking, is the
  // earlier one back (people here walk to and fro). The
  // pairs are chosen together, the most pairs and then the tightest: costs
  // scaled below one pair's worth, so that no saving in cost buys a pair fewer.
  const std::size_t n = out.size();
  if (n < 2) return out;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(n, n, 2.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      const SeenObject& a = out[i];
      const SeenObject& b = out[j];
      const double gap = b.first_seen_s - a.last_seen_s;
      if (i == j || gap < short_gap_s) continue;
      const double pace = std::clamp(std::max(a.velocity_mps.norm(), b.velocity_mps.norm()),
                                     rejoin_min_pace_mps, max_walk_mps);
      const double reach = same_place_m + pace * gap;
      const double apart = (b.first_position_m - a.position_m).norm();
      if (apart <= reach) cost(i, j) = apart / reach / static_cast<double>(n + 1);
    }
  const std::vector<int> next = perception::solveGatedAssignment(cost, 1.0);
  std::vector<char> has_prev(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (next[i] >= 0) has_prev[static_cast<std::size_t>(next[i])] = 1;
  std::vector<SeenObject> joined;
  for (std::size_t i = 0; i < n; ++i) {
    if (has_prev[i]) continue;  // not the first of its chain
    std::size_t last = i;
    while (next[last] >= 0) last = static_cast<std::size_t>(next[last]);
    joined.push_back(continued(out[i], out[last]));
  }
  std::sort(joined.begin(), joined.end(), [](const SeenObject& a, const SeenObject& b) {
    return a.first_seen_s < b.first_seen_s;
  });
  return joined;
}

int SceneMemory::fewestBetween(int class_id, double t0, double t1) const {
  std::vector<const SeenObject*> in;
  for (const auto& o : objects_)
    if (o.class_id == class_id && o.last_seen_s >= t0 && o.first_seen_s <= t1) in.push_back(&o);
  const std::size_t n = in.size();
  // i -> j: j may be i seen again (never at the same time, within reach).
  // Tracks seen at the same time are two objects here (a duplicate on one
  // spot is merged by the likely count, which bounds this one).
  std::vector<std::vector<int>> next(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      const SeenObject& a = *in[i];
      const SeenObject& b = *in[j];
      const double gap = b.first_seen_s - a.last_seen_s;
      const bool later =
          b.first_seen_s > a.first_seen_s || (b.first_seen_s == a.first_seen_s && j > i);
      if (!later) continue;
      if (gap >= 0 &&
          (b.first_position_m - a.position_m).norm() <= same_place_m + max_walk_mps * gap)
        next[i].push_back(static_cast<int>(j));
    }
  // Minimum path cover of the order = n - maximum matching (augmenting paths).
  std::vector<int> match_of(n, -1);
  std::vector<char> used;
  std::function<bool(int)> augment = [&](int i) {
    for (int j : next[static_cast<std::size_t>(i)]) {
      if (used[static_cast<std::size_t>(j)]) continue;
      used[static_cast<std::size_t>(j)] = 1;
      if (match_of[static_cast<std::size_t>(j)] < 0 ||
          augment(match_of[static_cast<std::size_t>(j)])) {
        match_of[static_cast<std::size_t>(j)] = i;
        return true;
      }
    }
    return false;
  };
  int matched = 0;
  for (std::size_t i = 0; i < n; ++i) {
    used.assign(n, 0);
    matched += augment(static_cast<int>(i));
  }
  // Never more than the likely count (its duplicates merged on the spot).
  return std::min(static_cast<int>(n) - matched,
                  static_cast<int>(seenBetween(class_id, t0, t1).size()));
}

std::vector<SeenObject> SceneMemory::glimpsedBetween(int class_id, double t0, double t1) const {
  std::vector<SeenObject> out;
  for (const auto& o : glimpses_)
    if (o.class_id == class_id && o.last_seen_s >= t0 && o.first_seen_s <= t1) out.push_back(o);
  return out;
}

std::vector<Walkway> SceneMemory::walkways(int class_id, double since_s) const {
  std::vector<Walkway> out;
  for (const auto* all : {&objects_, &glimpses_})
    for (const auto& o : *all)
      if (o.class_id == class_id && o.last_seen_s >= since_s && !o.trail.empty() &&
          (o.moving || (o.trail.front() - o.trail.back()).norm() > 0.5))
        out.push_back({o.trail, o.last_seen_s});
  return out;
}

}  // namespace sf::skills
