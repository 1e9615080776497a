#pragma once
// A route around what the local planner cannot see past (the planner-safety
// issue, item 4). The local planner searches a 7 m horizon on the line to the
// goal; behind a long wall that line ends at the wall and the vehicle hovers
// there. The route grid remembers, over the whole geofence, what the local
// map's window has seen of the flight heights (a 2-D grid of height slices, so
// that what left the window is not forgotten); a grid search (A*, 8-connected,
// unknown space optimistic: free) finds the way to the goal, kept away from
// walls where there is room; the local planner is given the farthest point of
// that route it can reach in a straight line.
//
// It is fed synchronously from the local map, not from the OctoMap global map:
// the OctoMap worker drops clouds under load, and a route that depends on the
// machine's speed would break "a seed gives the same flight".

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/local_map.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace sf::planning {

struct RouteParams {
  double resolution_m = 0.2;  ///< cell size (coarser when the geofence is larger than max_cells)
  int max_cells = 250000;     ///< grid size limit
  int slice_voxels = 3;       ///< height slices of this many local-map voxels
  float occupied_logodds = 2.0f;    ///< a voxel this sure blocks its cell (walls, not noise)
  double prefer_clearance_m = 1.0;  ///< closer than this to a wall costs more ...
  double wall_cost = 3.0;           ///< ... up to (1 + wall_cost) times the length at the wall
  int max_expansions = 400000;
};

/// Height band a route is for: slices that meet [z_min, z_max] count.
struct HeightBand {
  double z_min_m = 0.0, z_max_m = 3.0;
};

struct Route {
  bool found = false;
  std::vector<Eigen::Vector2d> points;  ///< from the start cell to the goal, simplified
  int expansions = 0;
  explicit operator bool() const { return found; }
};

class RouteGrid {
 public:
  RouteGrid() = default;
  RouteGrid(const geometry::Aabb& bounds, const RouteParams& params = {});

  /// Takes what the local map's window knows (its column summaries,
  /// LocalMap::summarizeColumns; slice k spans [z0 + k h, z0 + (k+1) h)): a
  /// slice with evidence in a cell becomes what the evidence says (occupied
  /// when any of its voxels is sure); slices without evidence keep what was
  /// known before.
  void update(const std::vector<perception::LocalMap::ColumnSummary>& columns, double z0_m,
              double slice_m);

  bool empty() const { return nx_ == 0; }
  /// Whether the cell containing p is blocked in the band (outside: blocked).
  bool blocked(const Eigen::Vector2d& p, const HeightBand& band) const;
  /// Distance from p to the nearest blocked cell in the band (as of the last
  /// route() call's band; capped at prefer_clearance_m + 1).
  double clearance(const Eigen::Vector2d& p) const;

  /// A* from `from` to `to`, keeping `clearance_m` from blocked cells (except
  /// near the two ends, so that a start or goal close to a wall can be left
  /// or reached). Recomputes the clearance field for the band.
  Route route(const Eigen::Vector2d& from, const Eigen::Vector2d& to, const HeightBand& band,
              double clearance_m);

  /// The farthest point of `route` within `horizon_m` (along it) of its point
  /// nearest `from`, that `from` sees in a straight line clear by
  /// `clearance_m`; when none is, the route's next point.
  Eigen::Vector2d lookAhead(const Route& route, const Eigen::Vector2d& from, double horizon_m,
                            double clearance_m) const;
  /// Whether the straight segment a-b keeps `clearance_m` from blocked cells
  /// (by the last clearance field), ignoring the first `skip_m` of it.
  bool segmentClear(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double clearance_m,
                    double skip_m = 0.0) const;

  double resolution() const { return res_; }

 private:
  int index(int ix, int iy) const { return iy * nx_ + ix; }
  bool cellOf(const Eigen::Vector2d& p, int* ix, int* iy) const;
  Eigen::Vector2d centerOf(int ix, int iy) const;
  std::uint16_t bandMask(const HeightBand& band) const;
  void updateClearance(std::uint16_t mask);

  RouteParams params_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  double res_ = 0.2;
  int nx_ = 0, ny_ = 0;
  double z0_ = 0.15, slice_m_ = 0.3;     ///< slice geometry, from the local map
  std::vector<std::uint16_t> occupied_;  ///< per cell, bit per height slice
  std::vector<float> clearance_;         ///< metres to the nearest blocked cell
};

}  // namespace sf::planning
