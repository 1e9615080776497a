#pragma once
// Multi-object tracker (paper §3.2): Hungarian assignment on horizontal centroid
// distances with a gate, one constant-velocity Kalman filter per track, a track
// lifecycle, moving/static classification by the speed threshold v_d held over
// several frames, and a reset when the innovation is too large.

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/kalman_filter.hpp"
#include "planner_core/perception/object_lifter.hpp"

#include <span>
#include <vector>

namespace sf::perception {

enum class TrackStatus { kTentative, kConfirmed, kLost };
enum class MotionState { kUnknown, kMoving, kStatic };
const char* to_string(TrackStatus s);
const char* to_string(MotionState s);

struct TrackerParams {
  /// The fixed filter: with `kf.adaptive` (the noise estimated per track) the
  /// flights measured worse (docs/benchmarks.md, eval-predictor).
  KalmanParams kf;
  double gate_m = 1.0;  ///< farther detections never associate with a track, m
  double reset_mahalanobis2 =
      30.0;              ///< squared innovation distance that counts as a tracking error
  int confirm_hits = 3;  ///< hits that turn a tentative track into a confirmed one ...
  double confirm_speed_sigma_mps =
      0.25;                           ///< ... once its velocity is known this well (sigma per axis)
  double tentative_timeout_s = 0.25;  ///< a tentative track unmatched this long is dropped
  double lost_after_s = 0.3;          ///< a confirmed track unmatched this long is lost
  double delete_after_s = 3.0;        ///< a lost track is forgotten after this long
  double moving_speed_mps = 0.3;      ///< v_d: above it a track is moving
  int motion_frames = 5;              ///< consecutive updates above/below v_d to change the verdict
  double size_smoothing = 0.2;  ///< weight of a new measurement in the smoothed body size, (0, 1]
  /// One person under two ids (found again after a miss, or a second track
  /// started beside a coasting one) is merged: a track is dropped when one
  /// measured now is within this of it (two bodies are never this close) ...
  double duplicate_m = 0.4;
  double duplicate_lost_m = 0.7;     ///< ... or, for a lost track, of where it would be ...
  double duplicate_speed_mps = 0.8;  ///< ... walking alike (velocities differ by less)
};

struct Track {
  int id = 0;
  TrackStatus status = TrackStatus::kTentative;
  MotionState motion = MotionState::kUnknown;
  ConstantVelocityKF kf;
  int class_id = kClassUnknown;
  double created_s = 0.0;
  double last_update_s = 0.0;  ///< time of the last fused measurement (the KF's time)
  int hits = 0;
  /// Of the hits since the last reset, those lifted through a structure
  /// (Object3D::through_structure): a track made mostly of them is a pillar or
  /// a wall caught at a box's edge, avoided but not counted as a person.
  int structure_hits = 0;
  int resets = 0;
  int above_vd = 0, below_vd = 0;
  Eigen::Vector2d born_m = Eigen::Vector2d::Zero();  ///< first position (since the last reset)
  double travelled_m = 0.0;  ///< farthest the filtered position has been from born_m
  /// Tracks measured in the same frame as this one at some time (most recent
  /// last, 16 kept): two bodies seen at once are two people, and neither is
  /// later dropped as a lost duplicate of the other, however close they walk.
  /// (Two boxes nearer than duplicate_m in one frame are still one body.)
  std::vector<int> seen_with;
  double width_m = 0.5;   ///< smoothed horizontal extent of the body, m
  double height_m = 1.7;  ///< smoothed top of the body above the floor, m

  /// Position and velocity extrapolated to time t (no state change).
  Eigen::Vector2d positionAt(double t_s) const {
    return kf.position() + kf.velocity() * (t_s - last_update_s);
  }
  /// The body's box at time t, grown by `margin_m`.
  geometry::Aabb boxAt(double t_s, double margin_m) const;
  bool isMoving() const { return motion == MotionState::kMoving; }
  bool mostlyThroughStructure() const { return 2 * structure_hits > hits; }
};

class Tracker {
 public:
  explicit Tracker(const TrackerParams& params = {});

  /// Fuses the objects measured at `stamp_s` (all from one frame). Call with an
  /// empty list for frames without detections so that tracks age.
  void update(std::span<const Object3D> objects, double stamp_s);

  const std::vector<Track>& tracks() const { return tracks_; }
  const TrackerParams& params() const { return params_; }
  /// Forgets a track (one perception has found impossible).
  void drop(int id) {
    std::erase_if(tracks_, [&](const Track& t) { return t.id == id; });
  }
  /// For each object of the last update, the id of the track it fed (or created), -1 if none.
  const std::vector<int>& lastAssignment() const { return last_assignment_; }

 private:
  void startTrack(const Object3D& o, double stamp_s);
  void fuse(Track& t, const Object3D& o, double stamp_s);
  void mergeDuplicates(double stamp_s);
  /// Records, for each track measured in the last update, the others measured with it.
  void noteSeenTogether();

  TrackerParams params_;
  std::vector<Track> tracks_;
  std::vector<int> last_assignment_;
  int next_id_ = 1;
};

}  // namespace sf::perception
