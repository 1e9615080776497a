#pragma once
// People who walked out of view may turn back. In every contact with a person
// in cruise or in place that `bench missions` still had (seeds 1 and 15, 420
// missions), the person had been tracked walking one way, was lost, turned
// round unseen and walked back into the vehicle 2.6 to 6.8 s after they were
// last measured, when their track was forgotten or still predicted walking on.
//
// A person last measured at p0 walking at speed s along u at time t0, who
// turns at an unknown time tau >= t0 and walks back at the same speed, is at
// time t at p0 + u a, with a = 2 s (tau - t0) - s (t - t0). Over every tau the
// hypotheses fill the segment a in [-s (t - t0), s (t - t0)] of their line:
// each point of it walks back at s, and its front (not turned yet) walks on,
// until a wall the map has seen turns it. Labelled by b = a + s (t - t0)
// = 2 s (tau - t0), a hypothesis keeps its label as it moves, so a place the
// camera sees free now rules out the labels there for good (a body stops the
// camera's rays). What is left is planned around as moving obstacles, widened
// with the distance walked for the speed and the line being only roughly kept,
// and forgotten after a while. One line, not a disc: a person may also walk
// off sideways, but the disc of every place they could reach froze the vehicle
// (possible unseen people, docs/benchmarks.md).

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/local_map.hpp"
#include "planner_core/perception/tracker.hpp"
#include "planner_core/planning/planning_problem.hpp"

#include <Eigen/Core>

#include <map>
#include <optional>
#include <utility>
#include <vector>

namespace sf::planning {

struct TurnBackParams {
  /// Off by default: over `bench missions` it fixed five of the contacts it
  /// was built for and caused as many others (docs/planner.md).
  bool enabled = false;
  bool plan_around = true;  ///< the planner keeps clear of them
  bool look = true;         ///< the heading looks where they would be, with nobody tracked to watch
  double min_speed_mps = 0.4;   ///< slower tracks are not walking anywhere in particular
  double forget_after_s = 8.0;  ///< after they were last measured
  /// Sideways spread per metre walked since: the way they walked as the
  /// filter knew it (twice the velocity's standard deviation across it over
  /// the speed), within these bounds.
  double min_lateral_per_m = 0.07;
  double max_lateral_per_m = 0.25;
  double max_lateral_m = 0.6;
  double along_per_m = 0.15;  ///< spread along the line (their speed), per metre walked
  double sample_m = 0.2;      ///< along the line, for what the camera sees
  /// A person tracked this near a hypothesis (beyond its spread) is taken for
  /// them: found again.
  double found_m = 1.0;
  /// A track lost this soon after it was last measured walking (a reset of
  /// its filter just before the loss starts it at rest).
  double walked_within_s = 1.0;
  int wall_frames = 10;  ///< a wall turns them where seen occupied in this many frames
  /// ... unless a lane of their width within this of their line passes it
  /// (a pillar is walked round), free for this far beyond where it starts.
  double detour_m = 1.0;
  double pillar_depth_m = 1.0;
};

/// One person who walked out of view and the hypotheses left of them.
struct WalkedAway {
  int track_id = -1;
  Eigen::Vector2d p0 = Eigen::Vector2d::Zero();  ///< last measured
  Eigen::Vector2d u = Eigen::Vector2d::UnitX();  ///< the way they walked
  double speed_mps = 0.0;
  double t0_s = 0.0;
  double half_width_m = 0.25;
  double height_m = 1.7;
  double lateral_per_m = 0.07;  ///< sideways spread per metre walked
  double wall_ahead_m = 1e9;    ///< along u from p0, where their body meets a wall
  double wall_behind_m = 1e9;   ///< the same along -u
  /// Labels still possible, sorted and disjoint; the last may be open (1e18):
  /// every label up to the front's.
  std::vector<std::pair<double, double>> alive;

  double walked(double t) const { return speed_mps * (t - t0_s); }
  /// The largest label that exists at t: turned by now, or the front.
  double topLabel(double t) const;
  /// Along-line extent at time t of the labels [b1, b2] (a1 > a2: none).
  std::pair<double, double> extent(double b1, double b2, double t) const;
  double lateral(double t, const TurnBackParams& p) const;
  double along(double t, const TurnBackParams& p) const;
};

class TurnBackMemory {
 public:
  explicit TurnBackMemory(const TurnBackParams& params = {}) : params_(params) {}

  /// Takes in the tracks lost this frame, rules out what the camera sees free
  /// now, and forgets what is found again, seen everywhere or too old.
  /// Where the vehicle is (of `radius_m`) rules out too: nobody walked into it.
  void update(double t, const std::vector<const perception::Track*>& tracks,
              const perception::LocalMap& map, const geometry::Aabb& geofence,
              const Eigen::Vector3d& vehicle_m, double radius_m);
  /// The hypotheses as the planner's moving obstacles over `segments` of `dt`
  /// from t0, grown by `grow_m` (the vehicle's radius and margins).
  std::vector<MovingObstacle> obstacles(double t0, int segments, double dt, double grow_m) const;
  /// Whether a hypothesis comes within `keep_m` of p at time t (above their
  /// heads plus keep_m does not count); `track_id` says whose.
  bool near(const Eigen::Vector3d& p, double t, double keep_m, int* track_id = nullptr) const;
  /// How far p is at time t from what `w`'s hypotheses may occupy (their
  /// bodies and spread; 1e18: none left).
  double distance(const WalkedAway& w, const Eigen::Vector2d& p, double t) const;
  /// The point of any hypothesis nearest to p at time t (their line's
  /// middle; none: nullopt) and how far p is from what they may occupy.
  std::optional<std::pair<Eigen::Vector2d, double>> nearest(const Eigen::Vector2d& p,
                                                            double t) const;
  const std::vector<WalkedAway>& people() const { return people_; }
  void clear() {
    people_.clear();
    walking_.clear();
  }
  const TurnBackParams& params() const { return params_; }

 private:
  /// Whether the camera saw, in the last frame, that no body stands at q.
  bool wallAt(const perception::LocalMap& map, const Eigen::Vector3d& p) const;
  bool wayPast(const perception::LocalMap& map, const Eigen::Vector2d& c, const Eigen::Vector2d& u,
               double half_width_m, double z) const;
  static bool seenFreeNow(const perception::LocalMap& map, const Eigen::Vector2d& q);
  void ruleOut(WalkedAway& w, double t, const perception::LocalMap& map,
               const Eigen::Vector3d& vehicle_m, double radius_m) const;

  TurnBackParams params_;
  std::vector<WalkedAway> people_;
  std::map<int, WalkedAway> walking_;  ///< per track, as last measured walking
};

}  // namespace sf::planning
