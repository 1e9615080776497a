#pragma once
// The per-frame static map: a dense voxel grid around the UAV kept as a ring
// buffer (moving the window clears only what leaves it), updated by ray casting
// depth points with log-odds (hit along the end voxel, miss along the way), and
// a Euclidean distance field for the planner's queries. Points inside the boxes
// of moving objects are not inserted and voxels at their current positions are
// cleared, so people leave no trails (paper Fig. 2 e-f).

#include "planner_core/geometry/box.hpp"
#include "planner_core/geometry/distance_map.hpp"
#include "planner_core/sensor/rgbd_frame.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

namespace sf::perception {

struct LocalMapParams {
  double resolution_m = 0.1;
  Eigen::Vector3i size_voxels =
      Eigen::Vector3i(128, 128, 32);  ///< window (12.8 x 12.8 x 3.2 m); powers of two, >= 8
  double window_z_min_m = -0.2;       ///< the window's floor in the world (z is not recentred)
  double recenter_distance_m = 1.0;   ///< move the window when the UAV is this far from its centre
  int pixel_stride = 4;               ///< integrate every n-th depth pixel in u and v
  int free_space_stride = 2;   ///< of those, every n-th in u and v is walked back for free space
  float hit_logodds = 0.85f;   ///< log-odds added to an end voxel
  float miss_logodds = -0.4f;  ///< log-odds added to a voxel a ray passes through
  float min_logodds = -2.0f;
  float max_logodds = 3.5f;
  float occupied_logodds = 0.7f;   ///< occupied when above this (p = 0.67)
  double distance_max_m = 1.0;     ///< the distance field saturates here
  double distance_floor_m = 0.15;  ///< occupied voxels below this height are floor: left out of the
                                   ///< distance field (altitude limits keep the UAV off the floor)
};

class LocalMap final : public geometry::DistanceMap {
 public:
  explicit LocalMap(const LocalMapParams& params = {});

  /// Moves the window so that it stays centred on `p_world` (with hysteresis).
  void recenter(const Eigen::Vector3d& p_world);
  /// Integrates a depth frame. Points inside any of `exclude` boxes are free-space
  /// evidence up to the object but never an obstacle.
  void integrate(const sensor::RgbdFrame& frame, std::span<const geometry::Aabb> exclude);
  /// Marks every voxel inside the boxes as free (where people walked). With
  /// `keep_seen_frames` > 0, a voxel seen occupied in that many frames is kept:
  /// what stood there before the track claimed it (a wall, a pillar taken
  /// for a person) is not erased by the claim.
  void clear(std::span<const geometry::Aabb> boxes, int keep_seen_frames = 0);
  /// Frames in which the voxel at p was hit while occupied, since it last was
  /// free (saturating at 255).
  int occupiedFrames(const Eigen::Vector3d& p) const;
  /// Frames integrated since a ray last reached the voxel at p (0: in the
  /// last one); INT_MAX when never, or outside the window.
  int framesSinceSeen(const Eigen::Vector3d& p) const;

  /// Inside the window and occupied. Unknown and outside count as free.
  bool isOccupied(const Eigen::Vector3d& p_world) const override;
  float logOdds(const Eigen::Vector3d& p_world) const;
  bool inWindow(const Eigen::Vector3d& p_world) const;

  /// Recomputes the distance field inside `region` (clamped to the window) from
  /// the current occupancy; obstacles up to distance_max_m outside the region
  /// are taken into account. Without a region: the whole window.
  void updateDistanceField();
  void updateDistanceField(const geometry::Aabb& region);
  /// Distance from p to the nearest occupied voxel centre, trilinear between
  /// voxel centres, saturating at distance_max_m; outside the last computed
  /// region it is distance_max_m. The gradient, when asked for, is exact for
  /// the interpolation.
  double distance(const Eigen::Vector3d& p_world,
                  Eigen::Vector3d* gradient = nullptr) const override;

  /// What the window knows of one floor column (x, y), in height slices:
  /// bit k of `occupied` when a voxel of slice k is at least `min_logodds`
  /// sure, of `seen` when a voxel of slice k has any evidence (hit or missed).
  /// Slice k spans [z0 + k h, z0 + (k+1) h), z0 the floor height (voxels below
  /// distance_floor_m left out), h = slice_voxels voxels; at most 16 slices.
  /// `recent` has bit k when a voxel of slice k was reached by a ray within
  /// the last `recent_frames` frames (0: none counts).
  struct ColumnSummary {
    Eigen::Vector2d center_m;
    std::uint16_t occupied = 0, seen = 0, recent = 0;
  };
  double sliceFloorM() const { return params_.distance_floor_m; }
  void summarizeColumns(int slice_voxels, float min_logodds, std::vector<ColumnSummary>* out,
                        int recent_frames = 0) const;

  /// Centres of the occupied voxels (for drawing and the global map).
  std::vector<Eigen::Vector3d> occupiedVoxels() const;
  /// Centres of the voxels that received a hit in the last integrate().
  const std::vector<Eigen::Vector3d>& lastHits() const { return last_hits_; }

  const LocalMapParams& params() const { return params_; }
  Eigen::Vector3d windowMin() const { return origin_.cast<double>() * params_.resolution_m; }
  Eigen::Vector3d windowMax() const {
    return (origin_ + params_.size_voxels).cast<double>() * params_.resolution_m;
  }

 private:
  Eigen::Vector3i toIndex(const Eigen::Vector3d& p) const;  // global voxel index
  bool inWindow(const Eigen::Vector3i& g) const;
  std::size_t storage(const Eigen::Vector3i& g) const;  // index into the ring buffer
  std::size_t ringIndex(int rx, int ry, int rz) const;  // from ring coordinates (g & (size - 1))
  Eigen::Vector3d center(const Eigen::Vector3i& g) const;
  void clearSlab(int axis, int global_from, int global_to);
  double distanceAtIndex(const Eigen::Vector3i& g) const;
  int framesSince(std::uint16_t mark) const;  ///< frames since a seen_ mark
  void addLogOdds(std::size_t i, int delta) {
    logodds_[i] = static_cast<std::int8_t>(std::clamp(logodds_[i] + delta, min_q_, max_q_));
  }

  LocalMapParams params_;
  Eigen::Vector3i origin_ = Eigen::Vector3i::Zero();  ///< global index of the window's min corner
  bool centered_ = false;

  // Log-odds in units of 1/16 (int8): small per-voxel arrays (log-odds, stamp,
  // occupied age, last-seen frame: 5 bytes) keep the window (512 k voxels)
  // close to cache for the ray casting. Voxels are stored
  // in 8 x 8 x 8 blocks so that a ray's consecutive voxels share cache lines.
  static constexpr float kLogOddsUnit = 1.0f / 16.0f;
  std::vector<std::int8_t> logodds_;
  int hit_q_ = 0, miss_q_ = 0, min_q_ = 0, max_q_ = 0, occupied_q_ = 0;
  int blocks_y_ = 0, blocks_z_ = 0;
  std::vector<float>
      distance_;  ///< metres, dense over [distance_lo_, distance_lo_ + distance_dims_)
  Eigen::Vector3i distance_lo_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i distance_dims_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i valid_lo_ = Eigen::Vector3i::Zero(), valid_hi_ = Eigen::Vector3i::Constant(-1);
  /// Every change to the occupancy or the window bumps the version. The field
  /// computed at a version for a region is exact inside it, so a request for a
  /// part of that region at the same version (the escapes of one step) reuses it.
  std::uint64_t version_ = 0;
  std::uint64_t field_version_ = ~std::uint64_t{0};
  Eigen::Vector3i field_lo_ = Eigen::Vector3i::Zero(), field_hi_ = Eigen::Vector3i::Constant(-1);
  std::vector<std::uint8_t> stamp_;  ///< per-voxel frame stamp, to update each voxel once per frame
  std::vector<std::uint8_t> age_;    ///< per-voxel frames hit while occupied, since last free
  static constexpr std::uint16_t kNeverSeen = 0xffff;
  std::vector<std::uint16_t> seen_;  ///< per-voxel frame (mod 2^15) a ray last reached it
  std::int64_t frames_ = 0;          ///< frames integrated
  int frame_stamp_ = 0;
  std::vector<Eigen::Vector3d> last_hits_;
};

}  // namespace sf::perception
