#pragma once
// The per-frame static map: a dense voxel grid around the UAV kept as a ring
// buffer (moving the window clears only what leaves it), updated by ray casting
// depth points with log-odds (hit along the end voxel, miss along the way), and
// a Euclidean distance field for the planner's queries. Points inside the boxes
// of moving objects are not inserted and voxels at their current positions are
// cleared, so people leave no trails (paper Fig. 2 e-f).

#include "planner_core/geometry/box.hpp"
#include "planner_core/sensor/rgbd_frame.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

namespace sf::perception {

struct LocalMapParams {
  double resolution_m = 0.1;
  Eigen::Vector3i size_voxels = Eigen::Vector3i(128, 128, 32);  ///< window extent (12.8 x 12.8 x 3.2 m)
  double window_z_min_m = -0.2;   ///< the window's floor in the world (z is not recentred)
  double recenter_distance_m = 1.0;  ///< move the window when the UAV is this far from its centre
  int pixel_stride = 4;           ///< integrate every n-th depth pixel in u and v
  float hit_logodds = 0.85f;      ///< log-odds added to an end voxel
  float miss_logodds = -0.4f;     ///< log-odds added to a voxel a ray passes through
  float min_logodds = -2.0f;
  float max_logodds = 3.5f;
  float occupied_logodds = 0.7f;  ///< occupied when above this (p = 0.67)
  double distance_max_m = 2.0;    ///< the distance field saturates here
};

class LocalMap {
 public:
  explicit LocalMap(const LocalMapParams& params = {});

  /// Moves the window so that it stays centred on `p_world` (with hysteresis).
  void recenter(const Eigen::Vector3d& p_world);
  /// Integrates a depth frame. Points inside any of `exclude` boxes are free-space
  /// evidence up to the object but never an obstacle.
  void integrate(const sensor::RgbdFrame& frame, std::span<const geometry::Aabb> exclude);
  /// Marks every voxel inside the boxes as free (people's current positions).
  void clear(std::span<const geometry::Aabb> boxes);

  /// Inside the window and occupied. Unknown and outside count as free.
  bool isOccupied(const Eigen::Vector3d& p_world) const;
  float logOdds(const Eigen::Vector3d& p_world) const;
  bool inWindow(const Eigen::Vector3d& p_world) const;

  /// Recomputes the distance field from the current occupancy (whole window).
  void updateDistanceField();
  /// Distance to the nearest occupied voxel centre (trilinear; saturates at
  /// distance_max_m; outside the window: distance_max_m); gradient optional.
  double distance(const Eigen::Vector3d& p_world, Eigen::Vector3d* gradient = nullptr) const;

  /// Centres of the occupied voxels (for drawing and the global map).
  std::vector<Eigen::Vector3d> occupiedVoxels() const;
  /// Centres of the voxels that received a hit in the last integrate().
  const std::vector<Eigen::Vector3d>& lastHits() const { return last_hits_; }

  const LocalMapParams& params() const { return params_; }
  Eigen::Vector3d windowMin() const { return origin_.cast<double>() * params_.resolution_m; }
  Eigen::Vector3d windowMax() const { return (origin_ + params_.size_voxels).cast<double>() * params_.resolution_m; }

 private:
  Eigen::Vector3i toIndex(const Eigen::Vector3d& p) const;  // global voxel index
  bool inWindow(const Eigen::Vector3i& g) const;
  std::size_t storage(const Eigen::Vector3i& g) const;     // index into the ring buffer
  Eigen::Vector3d center(const Eigen::Vector3i& g) const;
  void clearSlab(int axis, int global_from, int global_to);
  double distanceAtIndex(const Eigen::Vector3i& g) const;

  LocalMapParams params_;
  Eigen::Vector3i origin_ = Eigen::Vector3i::Zero();  ///< global index of the window's min corner
  Eigen::Vector3i distance_origin_ = Eigen::Vector3i::Zero();  ///< origin_ when the field was computed
  bool centered_ = false;
  std::vector<float> logodds_;
  std::vector<float> distance_;       ///< metres, window-local layout at distance_origin_
  std::vector<std::uint32_t> stamp_;  ///< per-voxel frame stamp, to update each voxel once per frame
  std::uint32_t frame_stamp_ = 0;
  std::vector<Eigen::Vector3d> last_hits_;
};

}  // namespace sf::perception
