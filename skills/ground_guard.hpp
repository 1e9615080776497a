#pragma once
// Take-off and landing among people. A climb or a descent is flown by the
// executor, straight up or down, and the autopilot does not steer it; what
// keeps it off people is this: no take-off while a person is in, or predicted
// to enter, the column the vehicle climbs through; a touchdown point clear of
// people's predicted positions, of the ways people were seen walking and of
// the walls; a descent watched all the way down (docs/skills.md, "Take-off and
// landing").

#include "planner_core/geometry/box.hpp"
#include "planner_core/perception/local_map.hpp"
#include "planner_core/perception/tracker.hpp"
#include "skills/scene_memory.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace sf::skills {

struct GroundParams {
  /// Nobody's body comes within this of the column's axis (plus half their
  /// width and the prediction's growing uncertainty).
  double clear_radius_m = 0.9;
  double sigma_growth_mps = 0.15;  ///< the predicted position's uncertainty, per second ahead
  double lost_track_s = 2.0;  ///< a lost track still counts this long after its last measurement
  /// A tentative track seen at least twice counts too (a person found again
  /// after a turn starts tentative), where it is, with its velocity unknown:
  /// its uncertainty grows this much per second instead.
  double tentative_growth_mps = 0.6;
  /// Take-off: nobody predicted in the column within the climb plus this ...
  double takeoff_watch_s = 3.0;
  double takeoff_wait_s = 30.0;  ///< ... else wait, up to this long, then the step fails
  /// Climbing: a person predicted in the column this soon stops the climb and
  /// the autopilot moves out of the way; the climb goes on after clear_hold_s clear.
  double climb_watch_s = 1.5;
  double clear_hold_s = 1.0;
  /// Landing: the touchdown point has nobody predicted within the descent plus
  /// land_watch_s, and lies walkway_clear_m from where someone was seen walking
  /// in the last walkway_memory_s; else the nearest point within
  /// land_search_radius_m that does.
  double land_watch_s = 4.0;
  double walkway_clear_m = 0.9;
  double walkway_memory_s = 60.0;
  /// A walkway goes on this far past both of its seen ends (a person's straight
  /// way seldom ends where the camera stopped seeing it) ...
  double walkway_extend_m = 1.5;
  /// ... and, where the executor draws it on (extendToWalls), on to the first
  /// wall seen or the geofence, up to this far.
  double walkway_extend_max_m = 8.0;
  /// Before choosing where to land, the camera turns toward the nearest person
  /// seen in the last look_memory_s when they are outside its view (at most
  /// look_max_s): the descent is watched only where the camera looks.
  double look_memory_s = 30.0;
  double look_max_s = 4.0;
  /// With nobody to look for, it turns toward the nearest place the camera
  /// has not seen in the last look_unseen_s, open from here at the camera's
  /// height (no wall between) and near enough for someone walking in at
  /// look_walk_speed_mps to reach before the descent ends (plus a second):
  /// a doorway, the corridor behind. 0 turns this off.
  double look_unseen_s = 2.0;
  double look_walk_speed_mps = 1.5;
  double land_search_radius_m = 3.0;
  double land_search_step_m = 0.5;
  double approach_speed_mps = 0.8;  ///< the way to a point moved to is checked at this speed
  double land_wait_s =
      30.0;  ///< no clear point this long: a landing step fails (a failsafe keeps trying)
  /// Waiting for a clear point where people were seen walking, the vehicle
  /// moves off their way (refuge) even with nobody tracked coming.
  bool wait_off_walkways = true;
  /// Descending: a person predicted at the point within the rest of the descent
  /// plus this aborts it: back up to abort_height_m, out of the way, and again.
  double descent_watch_s = 2.0;
  double abort_height_m = 1.0;
  /// ... and aside, to the refuge() that people's predictions miss by this
  /// much more than here (none: straight up).
  double abort_aside_gain_m = 0.3;
  /// Going back up after an abort: not there in this long (the planner
  /// holding the vehicle out of someone's way), the landing is chosen again
  /// from where it is.
  double retreat_s = 20.0;
  int land_attempts = 3;  ///< aborted descents before a landing step fails
  /// Walls and objects this far from the descent's column, up to the flight
  /// height; a point moved to keeps static_clear_m from them and from the
  /// geofence (the planner comes to a point much nearer a wall only slowly).
  double column_clear_m = 0.3;
  /// The geofence's edge, often a wall the camera has not seen, this far from
  /// the column: a 0.2 m body and 0.2 m for the drift of the position estimate
  /// and the hover's error (0.09 m in one take-off's climb; a home 0.11 m from
  /// an unseen wall was touched on the way down).
  double fence_clear_m = 0.4;
  double static_clear_m = 0.8;
  double touch_height_m = 0.12;  ///< below this the vehicle is down: no abort
};

/// A person in or coming into a column.
struct ColumnThreat {
  int track_id = -1;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  ///< where they are now (predicted)
  double distance_m = 0.0;                               ///< from the column's axis, now
  double in_s = 0.0;                                     ///< when the prediction enters the column
};

/// The first person (confirmed track, lost for less than lost_track_s, or
/// tentative and seen twice)
/// whose constant-velocity prediction enters the column at `xy` within
/// [t_s, t_s + horizon_s]; none when it is clear.
std::optional<ColumnThreat> columnThreat(const Eigen::Vector2d& xy,
                                         const std::vector<perception::Track>& tracks, double t_s,
                                         double horizon_s, const GroundParams& p);

/// Whether the column at `xy` from the floor to `top_z_m` is clear of what the
/// map has seen occupied, `radius_m` around it.
bool columnIsFree(const Eigen::Vector2d& xy, double top_z_m, double radius_m,
                  const perception::LocalMap& map);

struct TouchdownChoice {
  std::optional<Eigen::Vector2d> point;  ///< none: nothing clear within the search radius
  std::string why_not_wanted;            ///< why the wanted point was not taken (empty: it was)
};

/// A landing's question: where the vehicle is, where it was asked to land and
/// where it now means to.
struct TouchdownQuery {
  Eigen::Vector2d asked =
      Eigen::Vector2d::Zero();  ///< candidates stay within the search radius of it
  Eigen::Vector2d wanted = Eigen::Vector2d::Zero();  ///< taken when clear; the search centre
  Eigen::Vector3d here = Eigen::Vector3d::Zero();
  double t_s = 0.0;
  double descent_s = 0.0;  ///< how long going down takes from here
  geometry::Aabb geofence;
  double fence_margin_m = 0.0;
};

/// Where to touch down: `wanted` when it is clear (people now and over the
/// descent plus land_watch_s, walkways, walls, the geofence shrunk by its
/// margin) and so is the way there, else the clear point around `wanted`
/// (within the search radius of `asked`) nearest to the vehicle (among equally
/// near ones the farthest from people) whose straight way from `here`, flown
/// at approach_speed_mps, crosses no one's predicted position.
TouchdownChoice chooseTouchdown(const TouchdownQuery& q,
                                const std::vector<perception::Track>& tracks,
                                const std::vector<Walkway>& walkways,
                                const perception::LocalMap& map, const GroundParams& p);

/// Where to wait when no point is clear to land and a person is coming (or
/// the vehicle waits where people walk): the point within the search radius of
/// `q.here` (walls and the geofence kept as for a moved touchdown) that
/// people's predictions over `horizon_s` and the ways they walk miss by the
/// most, less 0.2 m per metre away, when that is at least `min_gain_m` more
/// than here; none otherwise.
std::optional<Eigen::Vector2d> refuge(const TouchdownQuery& q,
                                      const std::vector<perception::Track>& tracks,
                                      const std::vector<Walkway>& walkways,
                                      const perception::LocalMap& map, double horizon_s,
                                      const GroundParams& p, double min_gain_m = 0.5);

/// Distance from `xy` to the nearest walkway's polyline, each extended by
/// `extend_m` beyond its ends along its end directions (people walk on past
/// where they were last seen); 1e9 when there are none.
double walkwayDistance(const Eigen::Vector2d& xy, const std::vector<Walkway>& walkways,
                       double extend_m = 0.0);

/// Each walkway drawn on past both of its seen ends, straight along the
/// direction of its last half metre, to the first wall the map has seen at a
/// walker's height or the geofence, at most `max_m` (a group seen walking
/// down a hall goes on down it, past where the camera lost them). Walkways of
/// one point, or whose ends do not point anywhere, are kept as they are.
std::vector<Walkway> extendToWalls(std::vector<Walkway> walkways, const perception::LocalMap& map,
                                   const geometry::Aabb& geofence, double max_m);

}  // namespace sf::skills
