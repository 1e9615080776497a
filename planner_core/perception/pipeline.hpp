#pragma once
// The perception pipeline of one frame (paper Fig. 1, architecture.md steps
// 2-6): detect -> lift each box with the frame it describes -> track -> update
// the local map (people excluded and cleared) -> feed the global map now and
// then. Predictions for the planner are asked for separately, for the time
// intervals the planner needs.

#include "planner_core/perception/detection.hpp"
#include "planner_core/perception/global_map.hpp"
#include "planner_core/perception/local_map.hpp"
#include "planner_core/perception/object_lifter.hpp"
#include "planner_core/perception/predictor.hpp"
#include "planner_core/perception/tracker.hpp"

#include <deque>
#include <map>
#include <memory>
#include <vector>

namespace sf::perception {

struct PerceptionParams {
  LiftParams lift;
  TrackerParams tracker;
  PredictionParams prediction;
  LocalMapParams local_map;
  GlobalMapParams global_map;
  bool use_global_map = true;
  int global_map_every_n_frames = 10;  ///< feed OctoMap at 3 Hz from a 30 Hz camera
  float global_map_min_logodds =
      2.5f;  ///< only voxels this sure in the local map go global (walls, not
             ///< a person glimpsed at the image border for a frame or two)
  float min_detection_score = 0.3f;
  double exclusion_margin_m = 0.2;  ///< people's boxes grow by this before excluding/clearing
  bool keep_people_out_of_map =
      true;  ///< false: people go into the map like walls (the static baseline)
  /// A track keeps its body out of the map once it is moving and has walked
  /// this far: a claim without motion (a pillar taken for a person, someone
  /// standing) leaves the map as the camera sees it.
  double swept_min_travel_m = 0.5;
  double trail_spacing_m = 0.15;  ///< where it walked before that is cleared at this spacing
  /// A voxel seen occupied in this many frames is never cleared by a track
  /// (space occupied over time, without motion, is static).
  int keep_seen_frames = 30;
  /// A track measured through a wall (a wall seen for keep_seen_frames lies
  /// between the camera and it) is impossible: the lift went wrong; dropped.
  bool drop_tracks_behind_walls = true;
  /// Nothing stands on a person's head: a body lifted with static structure
  /// (occupied voxels seen in structure_above_frames frames) rising from its
  /// top, on its face toward the camera, is a pillar taken for a person, its
  /// foot at the floor where the lifter's check cannot see past the box
  /// (Object3D::through_structure: not counted as a person, and while it
  /// stands left to the map, below).
  bool structure_above_check = true;
  int structure_above_frames = 3;
  /// A track mostly lifted through structure that is not walking is the
  /// map's: what stands there is in it (a track that has not moved claims
  /// nothing), so it is not among the dynamic tracks the planner avoids,
  /// predicts and watches. (Wall ends taken for people in the narrow
  /// passage's opening, lost and drifting on a velocity made of noise, held
  /// the vehicle in front of it for 30 s, udepth; one watched beside a pillar
  /// turned the camera 110 degrees off the way while the vehicle flew on into
  /// a walker, pillar hall, seed 9, sim-realistic.)
  bool standing_structure_in_map_only = true;
  int history_frames = 4;  ///< frames kept to lift late detections
};

struct PerceptionTimings {
  double detect_ms = 0, lift_ms = 0, track_ms = 0, map_ms = 0;
  double total() const { return detect_ms + lift_ms + track_ms + map_ms; }
};

class PerceptionPipeline {
 public:
  PerceptionPipeline(const PerceptionParams& params, std::unique_ptr<Detector> detector);

  /// Processes one frame; results are available through the accessors.
  void process(const sensor::RgbdFrame& frame);

  Detector& detector() { return *detector_; }
  const Detector& detector() const { return *detector_; }
  const Tracker& tracker() const { return tracker_; }
  const LocalMap& localMap() const { return local_map_; }
  LocalMap& localMap() { return local_map_; }
  GlobalMap* globalMap() { return global_map_.get(); }
  const Predictor& predictor() const { return predictor_; }
  const std::vector<Object3D>& lastObjects() const { return objects_; }
  const PerceptionTimings& lastTimings() const { return timings_; }
  /// Boxes excluded from the map in the last frame (moving tracks' bodies now).
  const std::vector<geometry::Aabb>& lastExclusions() const { return exclusions_; }
  /// Boxes cleared in the last frame (moving tracks' bodies now, and once the
  /// way a track walked before it counted as moving).
  const std::vector<geometry::Aabb>& lastCleared() const { return cleared_; }
  /// Whether a track's body is kept out of the map (moving, and walked far enough).
  bool sweeps(const Track& t) const;
  double lastFrameTime() const { return last_stamp_s_; }
  /// Tracks dropped as impossible, since the start.
  int droppedTracks() const { return dropped_tracks_; }

  /// Confirmed or lost tracks classified as moving (what the user is told about).
  std::vector<const Track*> movingTracks() const;
  /// Tracks the planner avoids through their predictions: every track with at
  /// least `min_hits` measurements, confirmed or not (a person just seen is
  /// avoided before its velocity is certain; the prediction's uncertainty covers
  /// that), and static ones too (a person standing still may walk off, and a
  /// duplicate track must not clear them from the map unnoticed), but not a
  /// structure taken for a person and standing (standing_structure_in_map_only).
  std::vector<const Track*> dynamicTracks(int min_hits = 2) const;

 private:
  /// Whether static structure rises from the top of a lifted body seen from
  /// `camera` (PerceptionParams::structure_above_check).
  bool structureAbove(const Object3D& o, const Eigen::Vector3d& camera) const;
  PerceptionParams params_;
  std::unique_ptr<Detector> detector_;
  Tracker tracker_;
  Predictor predictor_;
  LocalMap local_map_;
  std::unique_ptr<GlobalMap> global_map_;
  std::deque<sensor::RgbdFrame> history_;  ///< recent frames (depth and pose; RGB dropped)
  std::vector<Object3D> objects_;
  std::vector<geometry::Aabb> exclusions_, cleared_;
  std::map<int, int> swept_since_;  ///< track id -> its reset count when it began to sweep
  PerceptionTimings timings_;
  double last_stamp_s_ = 0.0;
  std::int64_t frames_ = 0;
  int dropped_tracks_ = 0;
};

}  // namespace sf::perception
