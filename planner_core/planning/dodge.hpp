#pragma once
// The reflex of the last resort: when no plan is found and braking in place
// would leave the vehicle in a person's way, a short evasive manoeuvre from a
// fixed library of motion primitives (accelerate at the limit toward one of
// 16 horizontal directions, alone or climbing, for a while, then stop) is
// chosen by the least clearance it keeps over the next seconds to every
// person's expected position, and is kept off the walls. It needs no search:
// it is what is left when the search finds every way blocked by people's
// grown, uncertain prisms, as it does when one is already close (a walker
// ahead who turns round, a runner seen late). Braking straight is one of the
// primitives, so the reflex never does worse than braking by its own measure.

#include "planner_core/geometry/box.hpp"
#include "planner_core/geometry/bspline.hpp"
#include "planner_core/geometry/distance_map.hpp"
#include "planner_core/planning/planning_problem.hpp"

#include <Eigen/Core>

#include <vector>

namespace sf::planning {

/// A person as the reflex sees them: the expected position every `step_s`
/// from now (at[0] is now), and how far the vehicle's centre must stay from it
/// (body half-width, vehicle radius, some of the uncertainty).
struct DodgePerson {
  std::vector<Eigen::Vector2d> at;
  std::vector<double> keep_m;
  double top_m = 2.0;  ///< above this (plus the radius) the vehicle clears their head
};

struct DodgeProblem {
  double start_time_s = 0.0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(),
                  a = Eigen::Vector3d::Zero();
  const geometry::DistanceMap* map = nullptr;  ///< required
  geometry::Aabb bounds;                       ///< the geofence, kept as a wall is
  std::vector<DodgePerson> people;
  double step_s = 0.05;  ///< the people's sampling, and the manoeuvre's
};

struct DodgeParams {
  double knot_interval_s = 0.1;
  int directions = 16;
  std::vector<double> push_s{0.4, 0.8, 1.2};  ///< how long each primitive accelerates away
  double climb_mps = 0.8;                     ///< the climbing primitives' vertical speed
  /// Beyond the radius, to static obstacles and the fence. The map's distances
  /// are to occupied voxel centres: a wall's surface may be half a voxel
  /// (0.05 m) nearer, so this keeps 0.05 m of the surface besides.
  double wall_margin_m = 0.1;
  double horizon_s = 2.5;  ///< how far ahead clearance is scored
  /// Clearance beyond this counts no more: among primitives that keep it, the
  /// one that ends nearest to where the vehicle is wins (the gentlest).
  double enough_m = 0.5;
};

struct Dodge {
  geometry::UniformBspline trajectory;
  double clearance_m = 0.0;        ///< least margin to any person over the horizon (< 0: contact)
  double brake_clearance_m = 0.0;  ///< the same for braking straight
  bool braking = false;            ///< the best primitive is braking straight
};

/// The least clearance `traj` keeps to the problem's people over the horizon
/// from problem.start_time_s, or -1e9 when it comes within the radius and the
/// wall margin of a static obstacle or the bounds, or leaves the altitude limits.
double dodgeClearance(const geometry::UniformBspline& traj, const DodgeProblem& problem,
                      const VehicleLimits& limits, const DodgeParams& params = {});

/// The best primitive (braking straight among them); empty trajectory when
/// every one meets a static obstacle.
Dodge bestDodge(const DodgeProblem& problem, const VehicleLimits& limits,
                const DodgeParams& params = {});

}  // namespace sf::planning
