#pragma once
// What the vehicle has seen: every confirmed track of perception, remembered
// after it is lost, with the times it was seen. `detect` and `count` read it,
// never the simulator's ground truth. A person who leaves the view and comes
// back gets a new track; a track that starts where an earlier one (no longer
// seen) was heading counts as the same object, and so does a second track that
// starts on the very spot of one still seen, and one that starts within reach
// of where another was lost, walking away from there or back toward it along
// the other's way (a person who turned back), and, after a while, one that
// starts where an earlier one could have walked to at the pace it was seen
// walking (someone walking to and fro, seen again). fewestBetween() says how
// few people the tracks could be at the least, mostBetween() how many without
// that last rule.

#include "planner_core/perception/tracker.hpp"

#include <Eigen/Core>

#include <vector>

namespace sf::skills {

struct SeenObject {
  int track_id = 0;
  int class_id = 0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();          ///< where last seen
  Eigen::Vector2d first_position_m = Eigen::Vector2d::Zero();    ///< where first seen
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();        ///< as last seen
  Eigen::Vector2d first_velocity_mps = Eigen::Vector2d::Zero();  ///< as first seen
  double first_seen_s = 0.0, last_seen_s = 0.0;
  bool moving = false;
  /// Where it was seen, a point every trail_step_m of its way (the last one
  /// where last seen); at most kTrailPoints, the oldest dropped.
  std::vector<Eigen::Vector2d> trail;
};

/// A stretch of floor someone walked: where people walked, people walk again.
struct Walkway {
  std::vector<Eigen::Vector2d> points;  ///< a polyline
  double last_seen_s = 0.0;
};

class SceneMemory {
 public:
  /// Records the confirmed tracks of this frame, and glimpses: tentative
  /// tracks seen walking (at least glimpse_hits measurements) that were never
  /// confirmed.
  void update(const std::vector<perception::Track>& tracks, double t_s);
  /// Distinct objects of `class_id` seen within [t0, t1] (tracks of one object merged).
  std::vector<SeenObject> seenBetween(int class_id, double t0_s, double t1_s) const;
  /// The fewest distinct objects the same tracks could be: tracks never seen at
  /// the same time, the later starting within reach (max_walk_mps) of where the
  /// earlier was last seen, may be one object (a minimum path cover of that
  /// order). seenBetween(...).size() is the likely number, this the lower bound.
  int fewestBetween(int class_id, double t0_s, double t1_s) const;
  /// The most they are likely to be: the tracks chained only where one picks up
  /// soon after another (or on its spot), not where someone is seen again after
  /// short_gap_s or more. seenBetween() also takes those back, within the pace
  /// either track was seen walking (at least rejoin_min_pace_mps, at most
  /// max_walk_mps).
  int mostBetween(int class_id, double t0_s, double t1_s) const;
  /// The objects mostBetween() counts: each where last seen, none taken for
  /// another seen long before (what a safety check that looks for everyone reads).
  std::vector<SeenObject> everyoneBetween(int class_id, double t0_s, double t1_s) const;
  /// People glimpsed within [t0, t1] and never confirmed: a walker whose
  /// track stayed tentative because the camera turned away after a few frames
  /// (side corridor, seed 12, people varied: one passed the vehicle within a
  /// metre, walked on out of view, turned back and walked into it as it
  /// landed; never confirmed, they were not in the memory the landing looks
  /// through). Not counted (a glimpse may be a false detection); read where
  /// safety would rather look once too often.
  std::vector<SeenObject> glimpsedBetween(int class_id, double t0_s, double t1_s) const;
  /// The ways walked by moving objects of `class_id` last seen at or after
  /// `since_s`, glimpses included.
  std::vector<Walkway> walkways(int class_id, double since_s) const;

  double same_place_m = 1.0;  ///< a track starting this close to where another's velocity led ...
  double spread_mps = 0.5;    ///< ... (plus this much per second of gap) continues it
  double same_spot_m = 0.35;  ///< a track seen beside another, starting this close to it, is it
  /// A track starting where a person who turned back would be: within reach of
  /// where another was last seen at the pace either was seen going (at least
  /// turn_walk_mps, at most max_walk_mps), and walking away from there.
  double turn_walk_mps = 1.5;
  double max_walk_mps = 2.5;  ///< the fastest a person is taken to walk (fewestBetween)
  /// Within this gap the rules above say what a person did (walked on, turned
  /// back); after it, anywhere within reach at their pace (seenBetween()).
  double short_gap_s = 10.0;
  double rejoin_min_pace_mps = 0.8;  ///< a track seen standing may walk off at this pace
  double trail_step_m = 0.25;
  int glimpse_hits = 3;  ///< a tentative track measured this often, walking, is a glimpse
  /// Glimpses not seen for this long are forgotten (what reads them looks back
  /// 60 s at most; a server that runs for days does not keep every false one).
  double glimpse_keep_s = 300.0;
  static constexpr std::size_t kTrailPoints = 200;

 private:
  std::vector<SeenObject> chained(int class_id, double t0_s, double t1_s, bool rejoin) const;

  std::vector<SeenObject> objects_;   ///< one per track id
  std::vector<SeenObject> glimpses_;  ///< one per track id never (yet) confirmed
};

}  // namespace sf::skills
