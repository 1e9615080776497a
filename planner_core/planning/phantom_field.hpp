#pragma once
// Where a person could be whom the camera has not ruled out (the planner-
// safety issue, item 1; after the "phantom pedestrian" of automated driving).
//
// Over the local map's window, at person heights, a floor cell is *clear*
// when the camera reached it within the last `recent_s` (free, or a wall),
// a *wall* when it is sure static content, and otherwise a possible person:
// the edges of the field of view, shadows behind walls, pillars and people,
// places beyond the camera's range and places not seen lately. Tracked
// people's own cells are clear here (their prediction covers them). The field
// is the distance, around walls, from the nearest possible person; a possible
// person walks toward the UAV at up to `person_speed_mps`, so at time tau from
// now one may be anywhere within distance person_speed * (tau + latency) of a
// cell whose field is zero.
//
// Only sources within the cone the camera covers when it looks where the
// vehicle flies count (half-angle `cone_half_rad`, about the direction of
// travel): shadows of what stands ahead, the space beyond the camera's range,
// and what it looked away from. A person walking in from beside or behind,
// out of that cone, is outside what is covered (docs/safety.md, "What the way
// out guarantees"); the hover evasion and the heading's watch are for them.

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/local_map.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace sf::planning {

struct PhantomParams {
  /// Off by default: measured on the scene suite it costs more than it saves
  /// (docs/benchmarks.md, "bench scenes"); on, it is what the way out checks.
  bool enabled = false;
  double person_speed_mps = 2.5;  ///< the fastest walker assumed
  double latency_s = 0.2;         ///< detection and reaction delay a real person would gain
  double person_radius_m = 0.3;   ///< half a body's width plus margin
  double recent_s = 2.0;          ///< a place seen within this long is ruled out
  double resolution_m = 0.2;
  double z_min_m = 0.5, z_max_m = 1.6;  ///< the heights at which a person is seen
  float wall_logodds = 2.0f;            ///< local-map voxels this sure are walls
  double cone_half_rad = 0.76;          ///< the camera's half field of view (87 deg), set per frame
  double max_distance_m = 10.0;         ///< the field saturates here
};

class PhantomField {
 public:
  explicit PhantomField(const PhantomParams& params = {}) : params_(params) {}

  /// Recomputes the field from the local map (frame rate `rate_hz`, for
  /// "recently"), the footprints of tracked people (clear), the vehicle's
  /// position and direction of travel (unit, or zero: every source counts).
  void setCone(double half_rad) { params_.cone_half_rad = half_rad; }
  void update(const perception::LocalMap& map, double rate_hz,
              const std::vector<geometry::Aabb>& tracked, const Eigen::Vector2d& uav_xy,
              const Eigen::Vector2d& travel_dir);
  /// The same from column summaries (`recent` bits: seen lately) over a window.
  void update(const std::vector<perception::LocalMap::ColumnSummary>& columns, double z0_m,
              double slice_m, const Eigen::Vector2d& window_min, const Eigen::Vector2d& window_max,
              const std::vector<geometry::Aabb>& tracked, const Eigen::Vector2d& uav_xy,
              const Eigen::Vector2d& travel_dir);

  bool empty() const { return nx_ == 0; }
  /// Distance from p to the nearest possible unseen person (around walls),
  /// never more than the true distance; 0 at a source, max_distance_m outside the window.
  double distance(const Eigen::Vector2d& p) const;
  /// Whether a vehicle of `radius_m` at p, `tau_s` from now, is out of reach
  /// of every possible unseen person.
  bool outOfReach(const Eigen::Vector2d& p, double tau_s, double radius_m) const;
  /// The highest speed from which a vehicle at p, flying straight toward the
  /// nearest possible person for `commit_s` and then braking at `accel_mps2`,
  /// stops before one could reach it.
  double safeSpeed(const Eigen::Vector2d& p, double radius_m, double accel_mps2,
                   double commit_s) const;

  /// The source cells' centres (for drawing).
  std::vector<Eigen::Vector2d> sources() const;
  const PhantomParams& params() const { return params_; }
  double resolution() const { return params_.resolution_m; }

 private:
  int index(int ix, int iy) const { return iy * nx_ + ix; }

  PhantomParams params_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint8_t> state_;  ///< 0 clear, 1 wall, 2 source
  std::vector<float> distance_;
  std::vector<perception::LocalMap::ColumnSummary> columns_;  ///< scratch
};

}  // namespace sf::planning
