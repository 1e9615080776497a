#pragma once
// The autopilot: one step per sensor frame. Perception updates tracks and the
// map; the current trajectory is checked against both; the planner replans at a
// fixed rate, at once when a collision is predicted, and when no safe
// trajectory is found the vehicle brakes to a hover and keeps trying. The
// simulator and, later, the skills executor drive it through step() and fly
// reference(t). It does not know whether the frames come from a simulator.

#include "planner_core/geometry/bspline.hpp"
#include "planner_core/perception/pipeline.hpp"
#include "planner_core/planning/dodge.hpp"
#include "planner_core/planning/global_route.hpp"
#include "planner_core/planning/phantom_field.hpp"
#include "planner_core/planning/planner.hpp"
#include "planner_core/planning/turn_back.hpp"
#include "planner_core/planning/unseen_reach.hpp"

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace sf::autopilot {

struct VehicleState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
};

/// A point to track: position, velocity and acceleration feed-forward, heading.
struct Reference {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
};

enum class EventType {
  kGoalSet,             ///< a new goal was accepted
  kPersonDetected,      ///< a track became a confirmed moving obstacle
  kCollisionPredicted,  ///< the current trajectory would hit something: replanning at once
  kReplanned,           ///< a new trajectory after a predicted collision
  kNoSafeTrajectory,    ///< nothing safe found: braking to a hover, still trying
  kResumed,             ///< a safe trajectory again after braking
  kGoalReached,
  kEvading,      ///< hovering or holding at the goal, a person is coming: moving out of the way
  kGoalMoved,    ///< the goal is nearer a wall than the planner keeps: flying to `where` instead
  kSpeedRaised,  ///< people near: faster than the cruise speed asked for (`speed_mps`), once a goal
};
const char* to_string(EventType t);

struct Event {
  EventType type;
  double t_s = 0.0;
  int track_id = -1;  ///< for kPersonDetected / kCollisionPredicted, when a person is the cause
  Eigen::Vector3d where = Eigen::Vector3d::Zero();  ///< goal, person or braking point
  double speed_mps = 0.0;                           ///< person's speed for kPersonDetected
};

enum class Mode { kIdle, kFlying, kBraking, kArrived };
const char* to_string(Mode m);

struct AutopilotParams {
  perception::PerceptionParams perception;
  planning::PlannerParams planner;
  double replan_period_s = 0.1;  ///< routine replanning rate
  double horizon_m = 7.0;        ///< local goal distance
  double goal_tolerance_m = 0.3;
  /// A goal nearer a wall seen in the local map than the planner's clearance
  /// (radius, static margin and 5 cm) can never be reached: the nearest point
  /// within this distance that keeps the clearance is flown to instead (0: never).
  double goal_relax_m = 0.6;
  double check_horizon_s = 2.0;  ///< how far ahead the current trajectory is checked each frame
  double dynamic_margin_m =
      0.1;  ///< extra clearance to people's predicted prisms beyond the radius
  double prediction_horizon_s =
      3.0;  ///< people's prisms constrain the segments up to this far ahead
  double map_region_margin_m =
      2.0;  ///< distance field computed around start and local goal, grown by this
  /// People as static map content where seen and no prediction anywhere
  /// (EGO-Planner's assumption): no moving obstacles in the plan, escape points
  /// and the heading ranked by where people were last seen, no evasion while
  /// holding (it needs a prediction of someone walking in).
  bool static_baseline = false;
  double threat_distance_m = 2.0;  ///< heading: look at a person predicted to come this close
  double watch_distance_m = 6.0;   ///< heading: the only person known is watched while this near
  /// A cruise speed asked for (a goto's, "slowly") holds while no person is
  /// tracked this near; nearer, the planner has the vehicle's full speed ...
  double slow_cruise_clear_m = 5.0;
  /// ... and keeps it this long after one was last near: a walker lost from
  /// view behind a slow vehicle closes 5 m on it in 10 s at 0.5 m/s faster.
  double slow_cruise_hold_s = 10.0;
  double watch_lost_s = 1.0;  ///< ... a lost track only this long after it was last seen
  /// Fly where you have looked: when the space seen free ahead (lately; on the
  /// path and a radius to either side) is shorter than the stopping distance
  /// (v^2 / 2a + v * look_latency_s + radius + look_margin_m), the first place
  /// not seen free stays within the field of view, look_edge_rad inside its edge.
  double look_latency_s = 0.2;
  double look_margin_m = 0.5;
  double look_edge_rad = 0.17;
  /// ... and in speed (off: measured no better): toward a place never seen
  /// (or occupied) that the camera does not face, a plan is no faster than
  /// the vehicle could stop short of that place after turning the camera to
  /// it at look_yaw_rate_radps (and look_latency_s), never below
  /// look_min_speed_mps. The heading turns while the vehicle flies on, and a
  /// wall never looked at is met at the speed the plan had (Scene II, seed
  /// 19, people varied: 1.2 m/s into the wall before the goal, the camera 110
  /// degrees off on a walker behind).
  bool look_speed_cap = false;
  double look_yaw_rate_radps = 2.0;
  double look_min_speed_mps = 0.3;
  int look_recent_frames = 150;  ///< "seen free" means within this many frames (5 s at 30 Hz)
  /// "Seen free" also means that no person the camera has not seen could have
  /// walked there since (planning/unseen_reach.hpp, kept for this even with
  /// look_around off): a place seen 4 s ago with a corridor's unseen end 3 m
  /// beyond it is not free now. Off by default (docs/planner.md).
  bool look_ahead_reach = false;
  /// Turn before going: from a hover, toward a goal outside the field of view
  /// (look_edge_rad inside its edge), the vehicle holds where it is and turns
  /// to it first (the camera only sees ahead: backing into space seen seconds
  /// ago meets whoever walked in since). Not while a person is watched (moving
  /// out of their way comes first), not for goals nearer than
  /// turn_first_min_m, and for turn_first_timeout_s at most.
  bool turn_first = true;
  double turn_first_min_m = 0.5;
  double turn_first_speed_mps = 0.5;  ///< "from a hover": slower than this
  double turn_first_timeout_s = 3.0;
  bool evade_when_holding = true;  ///< hovering, move out of the way of a person coming
  /// A person near ahead walking away may turn round at any moment (the ends
  /// of a corridor, a group that changes its mind): within reversal_range_m,
  /// the plan also keeps clear of them walking back toward the vehicle from
  /// where they were last measured, their uncertainty as it is. Not in the
  /// way out's check: refusing plans for it froze and, going on with older
  /// ones, collided more (docs/benchmarks.md).
  bool reversal_hypothesis = true;
  double reversal_range_m = 4.0;
  /// ... over the plan's segments within this long (the time to stop or step
  /// aside); over the whole prediction horizon flights were slower for no gain.
  double reversal_horizon_s = 1.5;
  /// Nobody walks through a wall: where a moving person's prediction meets a
  /// wall the map has seen or the geofence's edge, they are also planned
  /// around as turned round there, walking back the way they came (two_crossing,
  /// seed 9, people varied: a walker lost as they went out of view toward the
  /// north wall was predicted on through it, turned there unseen, and came back
  /// into the vehicle while the camera watched the walker from the south).
  bool wall_turn_hypothesis = true;
  /// Nor is a person lost from view gone: walking somewhere when lost, they
  /// may have turned back at any moment since, and are planned around on
  /// their line (and looked for, with nobody tracked to watch) until the
  /// camera rules them out there, finds them, or turn_back.forget_after_s has
  /// passed (planning/turn_back.hpp). Off by default (measured no better on
  /// `bench missions`, docs/planner.md); never for the static baseline.
  planning::TurnBackParams turn_back;
  double evade_radius_m =
      1.5;  ///< when no way to the goal is safe, try escape points this far away
  /// Each frame the committed trajectory is checked against people's
  /// predictions over check_horizon_s, past its end too, where the vehicle
  /// holds (off: only up to its end, as before; for the test that shows why).
  bool check_past_end = true;
  /// Held short of its goal this long with nobody to watch, the heading turns
  /// toward the way it means to go (0: it keeps the one it had). At once, it
  /// changed short holds too and watched less around them (runner, pillar_hall).
  double look_toward_goal_after_s = 5.0;
  /// Escape points are tried farthest first from where people are expected
  /// over this long. 5 s (a point ahead of a walker on their own line ranks
  /// below one off it) took the corridor's 4 m request's near misses from 3
  /// to 2 of 20 but had the runner (seed 13) walked into: 2 s stays.
  double evade_rank_horizon_s = 2.0;
  /// When no escape is safe with people's full uncertainty, try them again
  /// with it capped at dodge_max_sigma_m rather than hover in a person's way.
  bool last_resort_dodge = true;
  double dodge_max_sigma_m = 0.1;
  /// And when that finds nothing either and braking straight would keep less
  /// than reflex_engage_m to a person's expected position (their body, the
  /// vehicle's radius and up to reflex_sigma_cap_m of their uncertainty kept
  /// besides), the reflex (planning/dodge.hpp): the motion primitive that
  /// keeps the most, re-chosen every frame until a plan is found again.
  bool use_reflex = true;
  planning::DodgeParams reflex_params;
  double reflex_engage_m = 0.3;
  double reflex_sigma_cap_m = 0.15;
  /// A route around what the local planner cannot see past: a grid search over
  /// what has been seen (planning/global_route.hpp) gives the local goal. Off
  /// for the static baseline (EGO-Planner has none).
  bool use_route = true;
  planning::RouteParams route;
  int route_every_n_frames = 10;  ///< the grid is fed and the route searched at 3 Hz
  /// Possible people the camera has not ruled out (planning/phantom_field.hpp):
  /// the speed is limited so that the vehicle could stop before one reached it.
  planning::PhantomParams phantom;
  int phantom_every_n_frames = 3;  ///< recomputed at 10 Hz
  /// A verified way out: a new trajectory is taken only when following it for
  /// commit_s and then braking in a straight line stays clear of the map, of
  /// every tracked person's prediction and of every possible unseen person;
  /// otherwise the current one goes on while its way out still checks, and
  /// else the vehicle brakes now (docs/safety.md).
  bool verify_way_out = true;
  double commit_s = 0.2;
  double min_phantom_speed_mps = 0.3;  ///< the speed limit from possible people never below this
  /// Looking around in place: hovering, turning to go, or going up or down
  /// (not travelling) with nobody to watch, the heading turns toward the
  /// direction (of look_sectors) it has looked at least lately, weighting
  /// each by how far it is open (walls from the grid of
  /// planning/unseen_reach.hpp; up to look_open_m), when that was more than
  /// look_around_age_s ago. An 87 degree camera sees a quarter of the way
  /// round; a walker does not see a drone. Off by default: measured on
  /// `bench missions` it is not yet a clear gain (docs/planner.md, "Looking
  /// round in place").
  bool look_around = false;
  planning::UnseenReachParams unseen_reach;
  int look_sectors = 16;
  double look_open_m = 6.0;
  double look_min_open_m = 1.0;  ///< a wall nearer than this: nobody comes from there
  double look_around_age_s = 1.5;
  /// 7.5 Hz at 30 frames/s: 1.5 m/s x 0.133 s is the grid's 0.2 m, a step
  /// each update (the set grows no faster than the walker's speed).
  int look_around_every_n_frames = 4;
};

struct CycleTimings {
  double perception_ms = 0.0;
  double planning_ms = 0.0;  ///< search + optimization (+ distance field) when a plan ran this step
  bool planned = false;
  double route_ms = 0.0;    ///< route grid update and search, when they ran this step
  double phantom_ms = 0.0;  ///< possible unseen people, when recomputed this step
  double reach_ms = 0.0;    ///< where a person could be by now (look_around), when updated
};

class Autopilot {
 public:
  Autopilot(const AutopilotParams& params, std::unique_ptr<perception::Detector> detector,
            const geometry::Aabb& geofence);

  /// Flies to `goal_m`; `max_speed_mps` > 0 flies slower than the vehicle's limit.
  void setGoal(const Eigen::Vector3d& goal_m, double t_s, double max_speed_mps = 0.0);
  /// Sets the heading to hold (after the vehicle was turned by someone else).
  void setHeading(double yaw_rad);
  /// Stop where it is: brake and hold.
  void hold(const VehicleState& state, double t_s);
  /// Whether holding still moves out of a person's way (params.evade_when_holding).
  /// Off while something else flies the vehicle (take-off, landing) or it is on
  /// the ground: the autopilot is not in control then.
  void setEvasionEnabled(bool on) { evasion_enabled_ = on; }

  /// Processes one frame; returns what happened.
  std::vector<Event> step(const sensor::RgbdFrame& frame, const VehicleState& state);
  /// The reference to track at time t.
  Reference reference(double t_s) const;

  Mode mode() const { return mode_; }
  const perception::PerceptionPipeline& perception() const { return perception_; }
  perception::PerceptionPipeline& perception() { return perception_; }
  const planning::PlanResult& lastPlan() const { return last_plan_; }
  const geometry::UniformBspline& trajectory() const { return trajectory_; }
  const CycleTimings& lastTimings() const { return timings_; }
  /// The goal flown to: the one set, or the nearest point to it that keeps
  /// the planner's clearance to the walls seen (params.goal_relax_m).
  std::optional<Eigen::Vector3d> goal() const { return goal_; }
  const AutopilotParams& params() const { return params_; }
  /// The heading the vehicle faces as the autopilot means it: where it flies,
  /// watches or was turned to, without the glances of looking around (what
  /// "forward" means to a user).
  double facingYaw() const { return facing_yaw_; }
  /// The moving obstacles handed to the last plan (for drawing).
  const std::vector<planning::MovingObstacle>& lastObstacles() const { return obstacles_; }
  /// The route to the goal the local goals are taken from (empty: none; the
  /// line to the goal is used).
  const planning::Route& route() const { return route_; }
  /// Possible unseen people (empty when off).
  const planning::PhantomField& phantoms() const { return phantoms_; }
  /// People lost from view who may have turned back (planning/turn_back.hpp).
  const planning::TurnBackMemory& turnedBack() const { return turn_back_; }
  /// Where a person could be by now (empty unless look_around or look_ahead_reach).
  const planning::UnseenReach& unseenReach() const { return reach_; }
  /// Why a new trajectory was refused in the last step (empty: none was).
  const std::string& lastRefusal() const { return refusal_; }
  /// Whether following `traj` from t for commit_s, then braking in a straight
  /// line, stays clear of the map, tracked people and possible unseen people;
  /// `why` says what it would touch.
  bool wayOutIsSafe(const geometry::UniformBspline& traj, double t, std::string* why,
                    bool phantoms = true) const;
  /// A point of a way out, `tau_s` after the time it starts from.
  struct WayOutPoint {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    double tau_s = 0.0;
  };
  /// The way out of `traj` from t, 0.05 s apart: commit_s along it, then
  /// braking in a straight line at the vehicle's deceleration to a stop.
  std::vector<WayOutPoint> wayOut(const geometry::UniformBspline& traj, double t) const;
  /// The way out of the trajectory being flown, from t; empty unless flying or
  /// braking.
  std::vector<WayOutPoint> wayOut(double t) const {
    if (mode_ != Mode::kFlying && mode_ != Mode::kBraking) return {};
    return wayOut(trajectory_, t);
  }

 private:
  bool trajectoryIsSafe(double t_now, int* track_hit) const;
  /// Whether a person's prediction comes near `p` within the check horizon.
  bool pointIsSafe(double t_now, const Eigen::Vector3d& p, int* track_hit) const;
  bool replan(double t_now, const VehicleState& state,
              const std::optional<Eigen::Vector3d>& escape);
  bool evade(double t_now, const VehicleState& state);
  /// The reflex of the last resort; true when it flies a primitive (or goes on
  /// with the one it chose before). `over_escape`: an escape was just planned,
  /// and a primitive replaces it only when the escape would touch a person
  /// and the primitive keeps clearly more.
  bool reflex(double t_now, const VehicleState& state, bool over_escape = false);
  void brake(const VehicleState& state, double t_now);
  /// The goal of the next plan: on the route or the line to the goal, at most
  /// `horizon_m` on (0: params_.horizon_m).
  Eigen::Vector3d localGoal(const Eigen::Vector3d& from, double horizon_m = 0.0) const;
  /// Moves goal_ off a wall seen too near the goal asked for (goal_relax_m).
  void relaxGoal(double t, std::vector<Event>* events);
  void updateRoute(const VehicleState& state);
  void updatePhantoms(double t, const VehicleState& state);
  void updateReach(double t, const VehicleState& state);
  /// The tracked people's footprints now (their cells are no unseen person).
  std::vector<geometry::Aabb> trackedFootprints(double t) const;
  bool verifying() const { return params_.verify_way_out && !params_.static_baseline; }
  /// The reversal hypothesis for `t` seen from `from` (params.reversal_*): the
  /// track walking back from where it was last measured (`at_s`: when it is
  /// judged near ahead), or nothing.
  std::optional<perception::Track> turnedRound(const perception::Track& t,
                                               const Eigen::Vector2d& from, double at_s) const;
  /// When the constant-velocity prediction of `t`, from its last measurement
  /// on, first meets a wall the map has seen or the geofence's edge (its body
  /// there), up to `until_s`; none when it does not.
  std::optional<double> meetsWall(const perception::Track& t, double until_s) const;
  std::vector<planning::MovingObstacle> forecast(double t0, int segments,
                                                 const Eigen::Vector2d& from) const;
  int forecastSegments() const;  ///< the prisms' segments: the prediction horizon's
  /// Whether a person tracked, or lost and not yet forgotten (at most
  /// watch_lost_s of their walk extrapolated), is within slow_cruise_clear_m of p.
  bool peopleNear(double t, const Eigen::Vector3d& p) const;
  /// Whether the vehicle follows the current trajectory: a plan starts on it.
  bool onTrajectory(double t, const VehicleState& state) const;
  /// Where a plan starts: on the current trajectory when the vehicle follows it.
  Eigen::Vector3d planStart(double t, const VehicleState& state) const;
  /// Whether a failed try's search could go differently with smaller prisms.
  static bool canDiffer(const planning::PlanInfo& tried,
                        const std::vector<planning::MovingObstacle>& prisms,
                        const std::vector<planning::MovingObstacle>& smaller);
  void updateHeading(double t, const VehicleState& state);
  /// Whether the vehicle holds and turns to a new goal before going (turn_first).
  bool turningFirst(double t, const VehicleState& state);
  /// The speed a plan may have toward space never seen that the camera does
  /// not face (AutopilotParams::look_speed_cap); 1e9 when none.
  double unseenSpeedCap(double t, const VehicleState& state) const;
  /// Whether `p` is not known free (never seen, or occupied); `lately`: or
  /// not seen within look_recent_frames.
  bool notSeenFree(const Eigen::Vector3d& p, bool lately) const;
  /// Path length ahead (along the trajectory) the camera has seen free
  /// (`lately`, see notSeenFree).
  double seenFreeAhead(double t, const VehicleState& state, Eigen::Vector3d* first_unseen = nullptr,
                       bool lately = true) const;
  /// Where a tracked person is expected at time t: their prediction, or for the
  /// static baseline where they were last seen.
  Eigen::Vector2d expectedPosition(const perception::Track& tr, double t) const;

  AutopilotParams params_;
  perception::PerceptionPipeline perception_;
  geometry::Aabb geofence_;
  std::optional<Eigen::Vector3d> goal_;
  std::optional<Eigen::Vector3d>
      asked_goal_;  ///< as setGoal had it (goal_ may be moved off a wall)
  bool goal_moved_said_ = false;
  int speed_raised_ = 0;         ///< 1: a plan flew faster than asked near people, 2: said so
  double people_near_s_ = -1e9;  ///< when a plan last found a person near (peopleNear)
  Mode mode_ = Mode::kIdle;
  bool evasion_enabled_ = true;
  geometry::UniformBspline trajectory_;
  planning::PlanResult last_plan_;
  planning::PlanInfo last_attempt_;  ///< the last plan tried, taken or not
  std::vector<planning::MovingObstacle> obstacles_;
  Reference hold_;
  double last_plan_t_ = -1e9;
  double speed_limit_mps_ = 0.0;  ///< 0: the vehicle's limit
  double yaw_ = 0.0;
  double held_since_s_ = -1.0;  ///< not travelling, short of the goal, since
  double facing_yaw_ = 0.0;     ///< yaw_ without looking around (facingYaw)
  double hfov_rad_ = 0.0;       ///< the camera's, from the frames
  std::set<int> announced_tracks_;
  CycleTimings timings_;
  planning::RouteGrid route_grid_;
  planning::Route route_;
  long frames_ = 0;
  bool route_stale_ = true;  ///< a new goal: search at the next step
  planning::PhantomField phantoms_;
  planning::TurnBackMemory turn_back_;
  planning::UnseenReach reach_;
  std::vector<double> looked_s_;  ///< per look sector, when it was last in view (-1: never)
  std::vector<perception::LocalMap::ColumnSummary> columns_;  ///< scratch
  double frame_rate_hz_ = 30.0;
  double last_frame_t_ = -1.0;
  std::string refusal_;
  bool tight_ = false;      ///< planning a last-resort dodge (evade)
  bool reflexing_ = false;  ///< flying a reflex primitive
  /// Turning to a new goal before going (turn_first): since when, or < 0.
  double turning_since_s_ = -1.0;
  bool turn_pending_ = false;  ///< a new goal: see at the next step whether to turn first
  bool watching_ = false;      ///< the heading watches a person (updateHeading)
  bool looking_back_ = false;  ///< ... or where one lost from view would be (turn_back)
};

}  // namespace sf::autopilot
