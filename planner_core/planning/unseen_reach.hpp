#pragma once
// Where a person could be by now, given what the camera has ruled out and
// when: the reachable set of a walker the camera has not seen (after the
// set-based occupancy prediction of automated driving, Koschi & Althoff's
// SPOT), kept over time on a floor grid.
//
// Each update, the set of places a person could be grows by walking speed
// times the time since the last one (a cell, 8-connected, around walls, per
// resolution_m walked, rounded up: never slower than person_speed_mps, faster
// by the rounding and up to sqrt 2 diagonally), and loses the cells the camera reached since (at
// person heights) and those of tracked people. What was never seen, what lies beyond the local
// map's window and what stood in a shadow stays possible. Unlike PhantomField, which counts a place
// as clear for a fixed time after it was seen, a place seen here is clear until a person could have
// walked to it from somewhere still possible: a look behind rules out the space behind for as long
// as it would take someone to come from beyond what the look reached.
//
// The autopilot keeps it while looking round is on and, in place, looks round
// along the directions its walls leave open (Autopilot, params.look_around);
// with params.look_ahead_reach the way ahead is seen free only outside it.

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/local_map.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace sf::planning {

struct UnseenReachParams {
  double person_speed_mps = 1.5;  ///< how fast the possible set grows
  double resolution_m = 0.2;
  double z_min_m = 0.5, z_max_m = 1.6;  ///< the heights at which a person is seen
  float wall_logodds = 2.0f;            ///< local-map voxels this sure are walls
  double own_radius_m = 0.5;            ///< the vehicle's own footprint is not a place to look at
  double max_distance_m = 20.0;         ///< distances saturate here
};

class UnseenReach {
 public:
  explicit UnseenReach(const UnseenReachParams& params = {}) : params_(params) {}

  /// Grows the possible set to time `t_s` and takes out what the local map
  /// reached in its last `recent_frames` frames, the `tracked` footprints and
  /// the vehicle's own at `uav_xy`.
  void update(const perception::LocalMap& map, int recent_frames, double t_s,
              const std::vector<geometry::Aabb>& tracked, const Eigen::Vector2d& uav_xy);
  /// The same from column summaries over a window (`recent`: reached since
  /// the last update).
  void update(const std::vector<perception::LocalMap::ColumnSummary>& columns, double z0_m,
              double slice_m, const Eigen::Vector2d& window_min, const Eigen::Vector2d& window_max,
              double t_s, const std::vector<geometry::Aabb>& tracked,
              const Eigen::Vector2d& uav_xy);

  bool empty() const { return nx_ == 0; }
  /// Distance around walls from `p` to the nearest place a person could be
  /// (0 inside it, or outside the grid); `toward`, when given, gets a point
  /// on the way there at most `look_m` from p (where to look).
  double nearest(const Eigen::Vector2d& p, Eigen::Vector2d* toward = nullptr,
                 double look_m = 2.0) const;
  /// How far from `from` along `bearing_rad` before a wall (max_m when none
  /// within it, or the grid ends).
  double openDistance(const Eigen::Vector2d& from, double bearing_rad, double max_m) const;
  /// Whether a person could be at p now.
  bool possible(const Eigen::Vector2d& p) const { return nearest(p) <= 0.0; }
  /// The centres of the cells a person could be in (for drawing).
  std::vector<Eigen::Vector2d> possibleCells() const;
  const UnseenReachParams& params() const { return params_; }

 private:
  int index(int ix, int iy) const { return iy * nx_ + ix; }
  /// Moves the grid to cover [lo, hi), keeping what overlaps; new cells are possible.
  void realign(const Eigen::Vector2i& lo, const Eigen::Vector2i& size);
  bool cellOf(const Eigen::Vector2d& p, int* ix, int* iy) const;
  void distanceFrom(const std::vector<std::uint8_t>& sources, std::vector<float>* out) const;

  UnseenReachParams params_;
  Eigen::Vector2i origin_ = Eigen::Vector2i::Zero();  ///< grid cell index of cell (0, 0)
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint8_t> possible_;  ///< 1: a person could be in the cell now
  std::vector<std::uint8_t> wall_;      ///< 1: a wall, as of the last update
  std::vector<float> distance_;         ///< around walls to the nearest possible cell, m
  double last_t_s_ = -1.0;
  std::vector<perception::LocalMap::ColumnSummary> columns_;  ///< scratch
};

}  // namespace sf::planning
