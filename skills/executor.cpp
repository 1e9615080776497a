#include "skills/executor.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace sf::skills {

using nlohmann::json;

const char* to_string(MissionStatus s) {
  switch (s) {
    case MissionStatus::kIdle:
      return "idle";
    case MissionStatus::kRunning:
      return "running";
    case MissionStatus::kSucceeded:
      return "succeeded";
    case MissionStatus::kFailed:
      return "failed";
    case MissionStatus::kCancelled:
      return "cancelled";
    case MissionStatus::kStopped:
      return "stopped";
    case MissionStatus::kInterrupted:
      return "interrupted";
  }
  return "?";
}

MissionStatus missionStatusFrom(const std::string& s) {
  for (auto m : {MissionStatus::kIdle, MissionStatus::kRunning, MissionStatus::kSucceeded,
                 MissionStatus::kFailed, MissionStatus::kCancelled, MissionStatus::kStopped,
                 MissionStatus::kInterrupted})
    if (s == to_string(m)) return m;
  return MissionStatus::kIdle;
}

MissionReport MissionReport::fromJson(const json& j) {
  MissionReport r;
  if (!j.is_object()) return r;
  r.id = j.value("id", "");
  r.status = missionStatusFrom(j.value("status", "idle"));
  r.reason = j.value("reason", "");
  r.steps_done = j.value("steps_done", 0);
  r.steps_total = j.value("steps_total", 0);
  r.started_s = j.value("started_s", 0.0);
  r.ended_s = j.value("ended_s", 0.0);
  r.results = j.value("results", json::object());
  r.reports = j.value("reports", std::vector<std::string>{});
  r.distance_m = j.value("distance_m", 0.0);
  r.summary = j.value("summary", "");
  return r;
}

json MissionEvent::toJson() const {
  json j = {{"type", type}, {"t_s", t_s}, {"message", message}, {"data", data}};
  if (!mission_id.empty()) j["mission_id"] = mission_id;
  if (step >= 0) {
    j["step"] = step;
    j["skill"] = skill;
  }
  return j;
}

json MissionReport::toJson() const {
  return {{"id", id},
          {"status", to_string(status)},
          {"reason", reason},
          {"steps_done", steps_done},
          {"steps_total", steps_total},
          {"started_s", started_s},
          {"ended_s", ended_s},
          {"duration_s", ended_s - started_s},
          {"results", results},
          {"reports", reports},
          {"distance_m", distance_m},
          {"summary", summary}};
}

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
json point(const Eigen::Vector3d& p) {
  return {p.x(), p.y(), p.z()};
}
std::string f1(double v) {
  return fixed(v, 1);
}
// Where a person last seen at `o` would be `for_s` later had they walked on:
// back the way they came from a wall the map has seen (nobody walks through
// one; the runner, taken on through the end of the corridor, was looked for
// beyond it while they came back the other way and walked into the vehicle).
Eigen::Vector2d walkedOn(const SeenObject& o, double for_s, const perception::LocalMap& map) {
  Eigen::Vector2d p = o.position_m, v = o.velocity_mps;
  const double speed = v.norm();
  constexpr double kStep = 0.1, kBodyM = 0.25, kChestZ = 1.0;
  for (double tau = 0.0; tau < for_s - 1e-9; tau += kStep) {
    const Eigen::Vector2d q = p + v * std::min(kStep, for_s - tau);
    const Eigen::Vector2d front = speed > 1e-6 ? Eigen::Vector2d(q + v / speed * kBodyM) : q;
    const Eigen::Vector3d at(front.x(), front.y(), kChestZ);
    if (map.inWindow(at) && map.isOccupied(at)) {
      v = -v;  // turned round there
      continue;
    }
    p = q;
  }
  return p;
}
}  // namespace

MissionExecutor::MissionExecutor(vehicle::Vehicle& vehicle, const ExecutorParams& params)
    : vehicle_(vehicle),
      params_(params),
      world_(worldInfo(vehicle.site())),
      monitor_(params.safety, world_.geofence.min, world_.geofence.max, world_.geofence_margin_m) {
  const auto s = vehicle_.state();
  landed_ = s.position_m.z() < 0.1;
  vehicle_.setArmed(!landed_);
  home_ = Eigen::Vector3d(s.position_m.x(), s.position_m.y(), 0.0);
  frame_yaw_ = s.yaw_rad;
  if (landed_) {
    hold_point_ = s.position_m;
    hold_point_.z() = 0.0;
    vehicle_.setManualReference(autopilot::Reference{hold_point_, {0, 0, 0}, {0, 0, 0}, s.yaw_rad});
  }
}

VehicleSnapshot MissionExecutor::snapshot() const {
  const auto s = vehicle_.state();
  VehicleSnapshot v;
  v.flying = !landed_;
  v.position_m = s.position_m;
  if (landed_) v.position_m.z() = 0.0;
  v.yaw_rad = landed_ ? s.yaw_rad : frame_yaw_;
  v.home_m = home_;
  v.battery_pct = vehicle_.battery().percent;
  return v;
}

VehicleSnapshot MissionExecutor::planning() const {
  VehicleSnapshot v = snapshot();
  if (planned_) v.position_m = *planned_;
  return v;
}

void MissionExecutor::emit(const std::string& type, const std::string& message, json data) {
  MissionEvent e;
  e.type = type;
  e.t_s = vehicle_.time();
  if (running()) e.mission_id = report_.id;  // later events are about no mission
  if (running() && step_ >= 0 && step_ < static_cast<int>(steps_.size())) {
    e.step = step_;
    e.skill = steps_[static_cast<std::size_t>(step_)].skill;
  }
  e.message = message;
  e.data = std::move(data);
  out_.push_back(std::move(e));
}

namespace {
// What a vehicle may still do when its battery forbids a mission: come down.
bool onlyComesDown(const std::vector<Step>& steps) {
  for (const Step& s : steps)
    if (s.skill != "land" && s.skill != "return_home" && s.skill != "report" &&
        s.skill != "detect" && s.skill != "count")
      return false;
  return true;
}
}  // namespace

std::string MissionExecutor::whyNotReady() const {
  if (running()) return "mission " + report_.id + " is running";
  if (maneuver_ == Maneuver::kLand) return "the vehicle is landing (" + maneuver_why_ + ")";
  if (maneuver_ == Maneuver::kReturnHome)
    return "the vehicle is returning home (" + maneuver_why_ + ")";
  if (paused_) return "no depth frames: holding until they return";
  for (Failsafe f : {Failsafe::kBatteryCritical, Failsafe::kBatteryLow})
    if (monitor_.active(f) && monitor_.actionFor(f) != FailsafeAction::kReport)
      return "the battery is at " + f1(vehicle_.battery().percent) + " %, below the " +
             f1(f == Failsafe::kBatteryLow ? monitor_.params().battery_low_percent
                                           : monitor_.params().battery_critical_percent) +
             " % a mission needs (it charges on the ground); only landing is allowed";
  return "";
}

std::string MissionExecutor::maneuver() const {
  switch (maneuver_) {
    case Maneuver::kReturnHome:
      return "return_home";
    case Maneuver::kLand:
      return "land";
    default:
      return "";
  }
}

const char* MissionExecutor::activity() const {
  switch (phase_) {
    case Phase::kTakeoffWait:
    case Phase::kClimb:
    case Phase::kGuard:
      return "takeoff";
    case Phase::kFly:
      return "cruise";
    case Phase::kLand:
      return "landing";
    case Phase::kYaw:
    case Phase::kWait:
    case Phase::kNone:
      break;
  }
  return landed_ ? "ground" : "in_place";
}

json MissionExecutor::failsafesJson() const {
  json out = json::array();
  for (int i = 0; i < kFailsafeCount; ++i) {
    const auto f = static_cast<Failsafe>(i);
    if (monitor_.active(f))
      out.push_back({{"failsafe", to_string(f)}, {"action", to_string(monitor_.actionFor(f))}});
  }
  return out;
}

bool MissionExecutor::start(const std::string& id, const std::vector<Step>& steps) {
  if (steps.empty()) return false;
  if (const std::string why = whyNotReady(); !why.empty()) {
    const bool battery_only = !running() && maneuver_ == Maneuver::kNone && !paused_;
    if (!(battery_only && onlyComesDown(steps))) return false;
  }
  report_ = {};
  report_.id = id;
  report_.status = MissionStatus::kRunning;
  report_.steps_total = static_cast<int>(steps.size());
  report_.started_s = vehicle_.time();
  report_.distance_m = -vehicle_.distanceFlown();  // completed at the end
  steps_ = steps;
  step_ = -1;
  scan_start_s_ = scan_end_s_ = -1.0;
  planned_.reset();
  VehicleSnapshot v = snapshot();
  double expected = 0.0;
  for (const Step& s : steps_) expected += expectedDuration(s, world_, v);
  std::string names;
  for (std::size_t i = 0; i < steps_.size() && i < 6; ++i)
    names += (i ? ", " : "") + steps_[i].skill;
  if (steps_.size() > 6) names += ", ...";
  emit("mission_started",
       "Starting: " + std::to_string(steps_.size()) + " step" + (steps_.size() == 1 ? "" : "s") +
           " (" + names + "), about " + std::to_string(static_cast<int>(std::ceil(expected))) +
           " s.",
       {{"steps", steps_.size()}, {"expected_duration_s", expected}});
  step_ = 0;
  phase_ = Phase::kNone;
  // Instant steps at the front run now; the first motion starts with the next tick.
  while (running() && phase_ == Phase::kNone) {
    if (step_ >= static_cast<int>(steps_.size())) {
      endMission(MissionStatus::kSucceeded, "");
      break;
    }
    startStep();
    if (running() && phase_ == Phase::kNone) finishStep();
  }
  return true;
}

std::vector<MissionEvent> MissionExecutor::takeEvents() {
  std::vector<MissionEvent> out;
  out.swap(out_);
  return out;
}

std::vector<MissionEvent> MissionExecutor::tick() {
  vehicle_.tick();
  memory_.update(vehicle_.tracks(), vehicle_.time());
  const auto state = vehicle_.state();
  for (const autopilot::Event& e : vehicle_.events()) {
    const std::string text = autopilotEventText(e, state, vehicle_.tracks());
    if (text.empty()) continue;
    json data = {{"t_s", e.t_s}};
    if (e.track_id >= 0) data["track_id"] = e.track_id;
    if (e.type == autopilot::EventType::kPersonDetected) {
      data["x_m"] = e.where.x();
      data["y_m"] = e.where.y();
      data["speed_mps"] = e.speed_mps;
    }
    if (e.type == autopilot::EventType::kNoSafeTrajectory) {
      // Said only when it lasts: a brake that a replan lifts within half a
      // second is not news.
      data["hover_at"] = point(e.where);
      pending_brake_ = {autopilot::to_string(e.type), text, data, vehicle_.time()};
      continue;
    }
    if (e.type == autopilot::EventType::kResumed && pending_brake_) {
      pending_brake_.reset();
      continue;
    }
    emit(autopilot::to_string(e.type), text, data);
  }
  if (pending_brake_ && vehicle_.time() - pending_brake_->t_s >= 0.5) {
    emit(pending_brake_->type, pending_brake_->message, pending_brake_->data);
    pending_brake_.reset();
  }
  reportFaults();
  checkSafety();
  // A dropout holds everything but a landing (which needs no camera).
  const bool blind_ok = phase_ == Phase::kLand && landing_.stage == LandStage::kDescend;
  if (paused_ && !blind_ok) {
    step_deadline_s_ += vehicle_.period();
    wait_until_s_ += vehicle_.period();
  } else if (maneuver_ != Maneuver::kNone) {
    updateManeuver();
  } else if (running()) {
    updateStep();
  }
  std::vector<MissionEvent> out;
  out.swap(out_);
  return out;
}

void MissionExecutor::hoverHere() {
  const auto s = vehicle_.state();
  vehicle_.setYawOverride(std::nullopt);
  if (landed_) {
    hold_point_ = s.position_m;
    hold_point_.z() = 0.0;
    vehicle_.setManualReference(autopilot::Reference{hold_point_, {0, 0, 0}, {0, 0, 0}, s.yaw_rad});
    return;
  }
  vehicle_.setHeading(vehicle_.facingYaw());
  vehicle_.hold(s);
  vehicle_.setManualReference(std::nullopt);
  vehicle_.setYawOverride(std::nullopt);
}

void MissionExecutor::startClimb(double z_target) {
  const auto s = vehicle_.state();
  vehicle_.hold(s);  // no goal: the climb is flown by the executor
  hold_point_ = s.position_m;
  climb_z_ = s.position_m.z();
  climb_target_z_ = z_target;
  yaw_ = s.yaw_rad;
  phase_ = Phase::kClimb;
}

bool MissionExecutor::updateClimb() {
  const double dt = vehicle_.period();
  const double dz = climb_target_z_ - climb_z_;
  const double step = params_.climb_speed_mps * dt;
  double vz = 0.0;
  if (std::abs(dz) <= step) {
    climb_z_ = climb_target_z_;
  } else {
    climb_z_ += dz > 0 ? step : -step;
    vz = dz > 0 ? params_.climb_speed_mps : -params_.climb_speed_mps;
  }
  // Straight up or down; the heading is the autopilot's (watching a person,
  // or looking around for whoever could be coming).
  yaw_ = vehicle_.reference().yaw_rad;
  vehicle_.setManualReference(autopilot::Reference{
      Eigen::Vector3d(hold_point_.x(), hold_point_.y(), climb_z_), {0, 0, vz}, {0, 0, 0}, yaw_});
  const auto s = vehicle_.state();
  const bool landing = climb_target_z_ <= 0.0;
  return climb_z_ == climb_target_z_ && std::abs(s.velocity_mps.z()) < 0.1 &&
         (landing ? s.position_m.z() < 0.08 : std::abs(s.position_m.z() - climb_target_z_) < 0.05);
}

void MissionExecutor::startFly(const Eigen::Vector3d& target, double speed) {
  vehicle_.setManualReference(std::nullopt);
  vehicle_.setGoal(target, speed);
  phase_ = Phase::kFly;
}

void MissionExecutor::startYaw(double delta) {
  // The autopilot keeps the position (and moves out of people's way); the
  // executor only turns the heading.
  const auto s = vehicle_.state();
  vehicle_.hold(s);
  vehicle_.setManualReference(std::nullopt);
  yaw_ = s.yaw_rad;
  yaw_end_ = s.yaw_rad + delta;
  yaw_step_ = (delta >= 0 ? 1.0 : -1.0) * params_.yaw_rate_radps * vehicle_.period();
  phase_ = Phase::kYaw;
}

bool MissionExecutor::updateYaw() {
  if (std::abs(yaw_end_ - yaw_) <= std::abs(yaw_step_))
    yaw_ = yaw_end_;
  else
    yaw_ += yaw_step_;
  vehicle_.setYawOverride(yaw_);
  const double err = std::remainder(vehicle_.state().yaw_rad - yaw_end_, 2 * std::numbers::pi);
  return yaw_ == yaw_end_ && std::abs(err) < 3.0 * kDeg;
}

namespace {
std::string threatText(const ColumnThreat& c) {
  return c.in_s < 0.05 ? "a person is " + fixed(c.distance_m, 1) + " m away"
                       : "a person " + fixed(c.distance_m, 1) + " m away is predicted within " +
                             fixed(c.in_s, 1) + " s";
}
}  // namespace

void MissionExecutor::startTakeoff(double altitude_m) {
  climb_target_z_ = altitude_m;
  waiting_since_s_ = -1.0;
  phase_ = Phase::kTakeoffWait;
}

bool MissionExecutor::updateTakeoffWait() {
  const auto s = vehicle_.state();
  const double t = vehicle_.time();
  const GroundParams& g = params_.ground;
  const auto threat = columnThreat(s.position_m.head<2>(), vehicle_.tracks(), t,
                                   descentTime(climb_target_z_) + g.takeoff_watch_s, g);
  if (!threat) {
    if (waiting_since_s_ >= 0.0) emit("takeoff_clear", "The way up is clear: taking off.");
    landed_ = false;
    vehicle_.setArmed(true);
    startClimb(climb_target_z_);
    return false;
  }
  if (waiting_since_s_ < 0.0) {
    waiting_since_s_ = t;
    emit("takeoff_waiting",
         "Waiting to take off: " + threatText(*threat) + " (I keep " + fixed(g.clear_radius_m, 1) +
             " m clear around the way up).",
         {{"track_id", threat->track_id},
          {"x_m", threat->position_m.x()},
          {"y_m", threat->position_m.y()}});
  }
  if (t - waiting_since_s_ > g.takeoff_wait_s) {
    failStep(threatText(*threat) + " after waiting " + f1(g.takeoff_wait_s) + " s to take off");
    return false;
  }
  extendDeadline();
  return false;
}

bool MissionExecutor::updateGuard() {
  // The autopilot holds, and moves out of the person's way; the climb goes on
  // from wherever it is once nobody is predicted in the column for a while.
  const double t = vehicle_.time();
  const GroundParams& g = params_.ground;
  const auto s = vehicle_.state();
  extendDeadline();
  const auto threat = columnThreat(vehicle_.reference().position_m.head<2>(), vehicle_.tracks(), t,
                                   g.climb_watch_s + g.clear_hold_s, g);
  if (threat || s.velocity_mps.norm() > 0.2) {
    clear_since_s_ = -1.0;
    return false;
  }
  if (clear_since_s_ < 0.0) clear_since_s_ = t;
  if (t - clear_since_s_ < g.clear_hold_s) return false;
  emit("climb_resumed", "Clear again: climbing on to " + f1(climb_target_z_) + " m.");
  startClimb(climb_target_z_);
  return false;
}

void MissionExecutor::startLanding(bool failsafe) {
  const auto s = vehicle_.state();
  landing_ = {};
  landing_.failsafe = failsafe;
  landing_.asked = landing_.wanted = s.position_m.head<2>();
  landing_.stage = LandStage::kChoose;
  landing_.next_choice_s = vehicle_.time();
  waiting_since_s_ = vehicle_.time();
  phase_ = Phase::kLand;
  vehicle_.hold(s);
  vehicle_.setManualReference(std::nullopt);
}

namespace {
constexpr double kHalfView = 35.0 * kDeg;  // well inside the camera's field of view
}  // namespace

bool MissionExecutor::lookBeforeLanding() {
  const double t = vehicle_.time();
  const auto s = vehicle_.state();
  const GroundParams& g = params_.ground;
  if (landing_.look_until_s >= 0.0) {
    const double err = std::remainder(s.yaw_rad - landing_.look_yaw_rad, 2 * std::numbers::pi);
    if (std::abs(err) > 10.0 * kDeg && t < landing_.look_until_s) return true;
    // Facing them, or out of time: the autopilot's heading again.
    landing_.look_until_s = -1.0;
    vehicle_.setHeading(landing_.look_yaw_rad);
    vehicle_.setYawOverride(std::nullopt);
    return false;
  }
  if (landing_.looked) return false;  // once
  landing_.looked = true;
  const Eigen::Vector2d here = s.position_m.head<2>();
  auto inView = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d d = p - here;
    return d.norm() < 0.3 || std::abs(std::remainder(std::atan2(d.y(), d.x()) - s.yaw_rad,
                                                     2 * std::numbers::pi)) < kHalfView;
  };
  // Where each would be now had they walked on (for at most 5 s, turning at
  // walls), the nearest (everyone the tracks may be: none taken for someone
  // seen long before). Glimpses too: a walker who stayed tentative is no less
  // there. (One standing in view, nearest, is not passed over for one out of
  // view: the camera turned away from the corridor's walker, who walked into
  // the landing, in 4 of its 40 requests as shipped.)
  std::optional<Eigen::Vector2d> nearest;
  std::vector<SeenObject> people =
      memory_.everyoneBetween(perception::kClassPerson, t - g.look_memory_s, t);
  for (SeenObject& o : memory_.glimpsedBetween(perception::kClassPerson, t - g.look_memory_s, t))
    people.push_back(std::move(o));
  for (const SeenObject& o : people) {
    const Eigen::Vector2d p = walkedOn(o, std::min(5.0, t - o.last_seen_s), vehicle_.localMap());
    if (!nearest || (p - here).norm() < (*nearest - here).norm()) nearest = p;
  }
  std::string text;
  bool unseen = false;
  if (nearest) {
    text = "toward where a person I saw would be now (" + f1(nearest->x()) + ", " +
           f1(nearest->y()) + ")";
  } else if ((nearest = unseenNearby())) {
    unseen = true;
    text = "toward (" + f1(nearest->x()) + ", " + f1(nearest->y()) +
           "), which I have not seen lately: someone could walk in from there";
  } else {
    return false;
  }
  if (inView(*nearest)) return false;
  const Eigen::Vector2d d = *nearest - here;
  const double yaw = std::atan2(d.y(), d.x());
  landing_.look_yaw_rad = yaw;
  landing_.look_until_s = t + g.look_max_s;
  vehicle_.setYawOverride(yaw);
  emit("landing_looking", "Before landing, looking " + text + ".",
       {{"x_m", nearest->x()}, {"y_m", nearest->y()}, {"unseen", unseen}});
  return true;
}

std::optional<Eigen::Vector2d> MissionExecutor::unseenNearby() const {
  const GroundParams& g = params_.ground;
  if (g.look_unseen_s <= 0.0) return std::nullopt;
  const auto s = vehicle_.state();
  const perception::LocalMap& map = vehicle_.localMap();
  // At the camera's height a place in view is seen; a person's body spans it.
  const double z = std::clamp(s.position_m.z(), 0.9, 1.5);
  const double reach = g.look_walk_speed_mps * (descentTime(s.position_m.z()) + 1.0);
  const int frames = static_cast<int>(std::ceil(g.look_unseen_s / vehicle_.period()));
  const Eigen::Vector2d here = s.position_m.head<2>();
  const double step = map.params().resolution_m;
  std::optional<Eigen::Vector2d> best;
  double best_d = reach;
  constexpr int kBearings = 16;
  for (int k = 0; k < kBearings; ++k) {
    const double a = 2.0 * std::numbers::pi * k / kBearings;
    // In view, the camera watches it already (and depth past its range never
    // counts as seen).
    if (std::abs(std::remainder(a - s.yaw_rad, 2 * std::numbers::pi)) < kHalfView) continue;
    const Eigen::Vector2d dir(std::cos(a), std::sin(a));
    for (double d = 1.0; d < best_d; d += step) {  // nearer, the camera cannot see
      // Past the geofence too: it binds the vehicle, not people.
      const Eigen::Vector2d q = here + d * dir;
      const Eigen::Vector3d p(q.x(), q.y(), z);
      if (map.isOccupied(p)) break;  // a wall: nobody comes through it
      if (map.framesSinceSeen(p) > frames) {
        best = q;
        best_d = d;
        break;
      }
    }
  }
  return best;
}

void MissionExecutor::chooseTouchdown() {
  const double t = vehicle_.time();
  const GroundParams& g = params_.ground;
  const auto s = vehicle_.state();
  landing_.next_choice_s = t + 0.5;
  const TouchdownQuery q =
      groundQuery(landing_.asked, landing_.wanted, s.position_m, descentTime(s.position_m.z()));
  const std::vector<Walkway> walkways = walkwaysSeen();
  const TouchdownChoice c = skills::chooseTouchdown(
      q, vehicle_.tracks(), landing_.ignore_walkways ? std::vector<Walkway>{} : walkways,
      vehicle_.localMap(), g);
  if (!c.point) {
    // Nowhere to land, and someone coming here or the vehicle where people
    // were seen walking: wait where they are not coming. (Waiting on a
    // walkway, the camera on a wall, the runner it no longer tracked ran into
    // it: runner, seed 6.)
    const Eigen::Vector2d here = s.position_m.head<2>();
    const bool coming = columnThreat(here, vehicle_.tracks(), t, 2.0, g).has_value();
    if (coming || (g.wait_off_walkways &&
                   walkwayDistance(here, walkways, g.walkway_extend_m) < g.walkway_clear_m))
      if (const auto away = refuge(q, vehicle_.tracks(), walkways, vehicle_.localMap(), 3.0, g,
                                   coming ? 0.5 : 0.3)) {
        emit("evading",
             (coming ? "A person is coming: waiting to land at (" : "Waiting to land at (") +
                 f1(away->x()) + ", " + f1(away->y()) +
                 (coming ? "), out of their way." : "), out of the way people walk."),
             {{"x_m", away->x()}, {"y_m", away->y()}});
        vehicle_.setGoal(Eigen::Vector3d(away->x(), away->y(), s.position_m.z()));
        landing_.touchdown = *away;
        landing_.stage = LandStage::kApproach;
        landing_.approach_until_s = t + 5.0 + (*away - s.position_m.head<2>()).norm() / 0.3;
        return;
      }
    if (!landing_.said_waiting)
      emit("landing_waiting",
           "Not landing yet: no clear place within " + f1(g.land_search_radius_m) + " m (here " +
               c.why_not_wanted + "). Hovering until one clears.",
           {{"reason", c.why_not_wanted}});
    landing_.said_waiting = true;
    if (!landing_.failsafe && t - waiting_since_s_ > g.land_wait_s)
      failStep("no clear place to land within " + f1(g.land_search_radius_m) + " m for " +
               f1(g.land_wait_s) + " s (" + c.why_not_wanted + ")");
    return;
  }
  landing_.said_waiting = false;
  waiting_since_s_ = t;
  landing_.touchdown = *c.point;
  const Eigen::Vector2d here = s.position_m.head<2>();
  // Within the autopilot's goal tolerance it is right above it.
  if ((*c.point - here).norm() > 0.4) {
    if (!c.why_not_wanted.empty() && (*c.point - landing_.wanted).norm() > 0.25)
      emit("landing_moved",
           "Landing at (" + f1(c.point->x()) + ", " + f1(c.point->y()) + ") instead of (" +
               f1(landing_.wanted.x()) + ", " + f1(landing_.wanted.y()) + "), " +
               f1((*c.point - landing_.asked).norm()) +
               " m from where I was to land: " + c.why_not_wanted + ".",
           {{"x_m", c.point->x()},
            {"y_m", c.point->y()},
            {"reason", c.why_not_wanted},
            {"asked", {landing_.asked.x(), landing_.asked.y()}}});
    landing_.said_moved = true;
    landing_.wanted = landing_.touchdown = *c.point;  // moved once, it does not go back
    const double z = std::max(s.position_m.z(), world_.min_altitude_m);
    vehicle_.setGoal(Eigen::Vector3d(c.point->x(), c.point->y(), z));
    landing_.stage = LandStage::kApproach;
    landing_.approach_until_s = t + 5.0 + (*c.point - here).norm() / 0.3;
    return;
  }
  // Right above it: down, watched.
  if ((here - landing_.asked).norm() > 0.5 && !landing_.said_moved)
    emit("landing_moved",
         "Landing here at (" + f1(here.x()) + ", " + f1(here.y()) + "), " +
             f1((here - landing_.asked).norm()) + " m from where I was to land (" +
             f1(landing_.asked.x()) + ", " + f1(landing_.asked.y()) + "), out of people's way.",
         {{"x_m", here.x()},
          {"y_m", here.y()},
          {"asked", {landing_.asked.x(), landing_.asked.y()}}});
  landing_.touchdown = here;
  startClimb(0.0);
  phase_ = Phase::kLand;
  landing_.stage = LandStage::kDescend;
}

bool MissionExecutor::updateLanding() {
  const double t = vehicle_.time();
  const GroundParams& g = params_.ground;
  switch (landing_.stage) {
    case LandStage::kChoose:
      extendDeadline();
      if (lookBeforeLanding()) return false;
      if (t >= landing_.next_choice_s) chooseTouchdown();
      return false;
    case LandStage::kApproach:
    case LandStage::kRetreat:
      if (landing_.stage == LandStage::kRetreat) extendDeadline();
      if (vehicle_.mode() != autopilot::Mode::kArrived &&
          !(landing_.stage == LandStage::kRetreat && t > landing_.retreat_until_s)) {
        // The planner may settle short of a point near a wall: near it and
        // still is as good as there (the choice is checked again from here).
        const auto s = vehicle_.state();
        const bool still = landing_.stage == LandStage::kApproach && s.velocity_mps.norm() < 0.1 &&
                           (s.position_m.head<2>() - landing_.touchdown).norm() < 0.6;
        if (!still) landing_.still_since_s = -1.0;
        if (still && landing_.still_since_s < 0.0) landing_.still_since_s = t;
        // A point the planner does not reach in good time (braking, or
        // hovering short of it): where the vehicle is will do, unless a
        // person is predicted there; the ways people walked are given up.
        const bool late = landing_.stage == LandStage::kApproach && t > landing_.approach_until_s;
        if (late) {
          landing_.ignore_walkways = true;
          emit("landing_moved", "I cannot get to (" + f1(landing_.touchdown.x()) + ", " +
                                    f1(landing_.touchdown.y()) +
                                    "): landing nearer, where no one is predicted.");
        } else if (!still || t - landing_.still_since_s < 1.0) {
          return false;
        }
        landing_.wanted = s.position_m.head<2>();
      }
      if (landing_.stage == LandStage::kRetreat && !landing_.failsafe &&
          landing_.aborts >= g.land_attempts) {
        failStep("people kept coming to the landing place (" + std::to_string(landing_.aborts) +
                 " descents aborted)");
        return false;
      }
      landing_.stage = LandStage::kChoose;
      landing_.next_choice_s = t;
      return false;
    case LandStage::kDescend:
      break;
  }
  const auto s = vehicle_.state();
  if (s.position_m.z() > g.touch_height_m) {
    const double horizon = descentTime(s.position_m.z()) + g.descent_watch_s;
    if (const auto threat = columnThreat(landing_.touchdown, vehicle_.tracks(), t, horizon, g)) {
      ++landing_.aborts;
      const double up = std::max(s.position_m.z(), g.abort_height_m);
      // Up, and aside off their predicted way where there is room: straight
      // up stays in the way of anyone taller than abort_height_m (pillar
      // hall, seed 21, people varied: a walker 1.7 m tall met the vehicle
      // climbing back where it had aborted).
      const TouchdownQuery q =
          groundQuery(s.position_m.head<2>(), s.position_m.head<2>(),
                      Eigen::Vector3d(s.position_m.x(), s.position_m.y(), up), descentTime(up));
      const auto aside = refuge(q, vehicle_.tracks(),
                                landing_.ignore_walkways ? std::vector<Walkway>{} : walkwaysSeen(),
                                vehicle_.localMap(), horizon, g, g.abort_aside_gain_m);
      const Eigen::Vector2d to = aside.value_or(s.position_m.head<2>());
      emit("landing_aborted",
           "Landing aborted at " + f1(s.position_m.z()) + " m: " + threatText(*threat) +
               " of the landing place. " +
               (up > s.position_m.z() + 0.05 ? "Going back up to " + f1(up) + " m"
                                             : "Holding " + f1(up) + " m up") +
               (aside ? " and moving aside to (" + f1(to.x()) + ", " + f1(to.y()) + ")" : "") +
               ", out of the way.",
           {{"track_id", threat->track_id},
            {"z_m", s.position_m.z()},
            {"aborts", landing_.aborts},
            {"x_m", to.x()},
            {"y_m", to.y()}});
      vehicle_.setManualReference(std::nullopt);
      vehicle_.setGoal(Eigen::Vector3d(to.x(), to.y(), up));
      landing_.stage = LandStage::kRetreat;
      landing_.retreat_until_s = t + g.retreat_s;
      return false;
    }
  }
  if (!updateClimb()) return false;
  landed_ = true;
  planned_.reset();
  vehicle_.setArmed(false);
  hoverHere();  // on the floor
  return true;
}

void MissionExecutor::startInPlace(const Step& st) {
  const json& a = st.args;
  const auto s = vehicle_.state();
  if (st.skill == "turn") {
    // From the heading "forward" means (not where it turned to look).
    const double end = a.contains("yaw_deg") ? frame_yaw_ + a["yaw_deg"].get<double>() * kDeg
                                             : a["heading_deg"].get<double>() * kDeg;
    frame_yaw_ = std::remainder(end, 2 * std::numbers::pi);
    startYaw(a.contains("yaw_deg") ? end - s.yaw_rad
                                   : std::remainder(end - s.yaw_rad, 2 * std::numbers::pi));
  } else if (st.skill == "hover") {
    hoverHere();
    wait_until_s_ = vehicle_.time() + a["duration_s"].get<double>();
    phase_ = Phase::kWait;
  } else if (st.skill == "scan") {
    startYaw(a["sweep_deg"].get<double>() * kDeg);
  }
}

TouchdownQuery MissionExecutor::groundQuery(const Eigen::Vector2d& asked,
                                            const Eigen::Vector2d& wanted,
                                            const Eigen::Vector3d& here, double descent_s) const {
  TouchdownQuery q;
  q.asked = asked;
  q.wanted = wanted;
  q.here = here;
  q.t_s = vehicle_.time();
  q.descent_s = descent_s;
  q.geofence = world_.geofence;
  q.fence_margin_m = world_.geofence_margin_m;
  return q;
}

std::vector<Walkway> MissionExecutor::walkwaysSeen() const {
  const GroundParams& g = params_.ground;
  return extendToWalls(
      memory_.walkways(perception::kClassPerson, vehicle_.time() - g.walkway_memory_s),
      vehicle_.localMap(), world_.geofence, g.walkway_extend_max_m);
}

std::optional<Eigen::Vector3d> MissionExecutor::standAside(const Step& st) {
  const GroundParams& g = params_.ground;
  const auto walkways = walkwaysSeen();
  const auto s = vehicle_.state();
  if (walkways.empty() ||
      walkwayDistance(s.position_m.head<2>(), walkways, g.walkway_extend_m) >= g.walkway_clear_m)
    return std::nullopt;
  VehicleSnapshot v = snapshot();
  const TouchdownQuery q = groundQuery(s.position_m.head<2>(), s.position_m.head<2>(), s.position_m,
                                       std::min(10.0, expectedDuration(st, world_, v)));
  GroundParams near = g;
  near.land_search_radius_m = std::min(g.land_search_radius_m, 2.0);
  const TouchdownChoice c =
      skills::chooseTouchdown(q, vehicle_.tracks(), walkways, vehicle_.localMap(), near);
  if (!c.point || (*c.point - s.position_m.head<2>()).norm() < 0.3) return std::nullopt;
  const Eigen::Vector3d to(c.point->x(), c.point->y(), s.position_m.z());
  emit("standing_aside",
       "First " + f1((to - s.position_m).norm()) + " m aside to (" + f1(to.x()) + ", " +
           f1(to.y()) + "), off the way people were seen walking.",
       {{"x_m", to.x()}, {"y_m", to.y()}, {"reason", c.why_not_wanted}});
  return to;
}

void MissionExecutor::instantSkill(const Step& st) {
  const double t = vehicle_.time();
  if (st.skill == "detect" || st.skill == "count") {
    const std::string cls = st.args["class"].get<std::string>();
    const int class_id = 0;  // person: the only class the detectors report
    const bool scanned = scan_end_s_ >= report_.started_s && scan_start_s_ >= 0;
    auto seen = scanned ? memory_.seenBetween(class_id, scan_start_s_, scan_end_s_)
                        : memory_.seenBetween(class_id, report_.started_s, t);
    const std::size_t all_seen = seen.size();
    // Near a place: those last seen within radius_m of it.
    std::string near_text;
    if (st.args.contains("near")) {
      const Landmark* l = world_.findLandmark(st.args["near"].get<std::string>());
      const double r = st.args["radius_m"].get<double>();
      if (l) {
        std::erase_if(seen, [&](const SeenObject& o) {
          return (o.position_m.head<2>() - l->position_m.head<2>()).norm() > r;
        });
        near_text = " within " + f1(r) + " m of " + placeName(l->name);
      }
    }
    json objs = json::array();
    for (const auto& o : seen)
      objs.push_back({{"x_m", o.position_m.x()},
                      {"y_m", o.position_m.y()},
                      {"speed_mps", o.velocity_mps.norm()},
                      {"moving", o.moving},
                      {"last_seen_s", o.last_seen_s}});
    const int fewest_all = scanned ? memory_.fewestBetween(class_id, scan_start_s_, scan_end_s_)
                                   : memory_.fewestBetween(class_id, report_.started_s, t);
    // Each person seen twice is one track too many: of those kept, at most
    // that many are doubles.
    const int fewest =
        std::max(0, static_cast<int>(seen.size()) - (static_cast<int>(all_seen) - fewest_all));
    // And as many as the tracks are when nobody seen again after a while is
    // taken for someone seen before (near a place: at most all of those).
    const int most_all = scanned ? memory_.mostBetween(class_id, scan_start_s_, scan_end_s_)
                                 : memory_.mostBetween(class_id, report_.started_s, t);
    const int most =
        std::max(static_cast<int>(seen.size()),
                 static_cast<int>(seen.size()) + most_all - static_cast<int>(all_seen));
    json result = {
        {"class", cls},
        {"count", seen.size()},
        {"count_min", fewest},
        {"count_max", most},
        {"sure", fewest == static_cast<int>(seen.size()) && most == static_cast<int>(seen.size())},
        {"objects", objs},
        {"source", scanned ? "last scan" : "seen during this mission"}};
    // How sure: the tracks could be fewer people when some were never seen at
    // the same time and one could have walked from one to the other.
    std::string doubt;
    if (fewest < static_cast<int>(seen.size()))
      doubt = " (perhaps only " + std::to_string(fewest) +
              ": some were never in view at the same time and could be the same person)";
    else if (most > static_cast<int>(seen.size()))
      doubt = " (perhaps as many as " + std::to_string(most) +
              ": I took some seen again after a while for people seen before)";
    if (st.args.contains("as")) report_.results[st.args["as"].get<std::string>()] = result;
    std::string text;
    if (st.skill == "count") {
      text = "I count " + countText(seen.size(), cls) + near_text +
             (scanned ? " in the scan" : " so far on this mission") + doubt + ".";
    } else {
      text = "I see " + countText(seen.size(), cls) + near_text;
      const auto state = vehicle_.state();
      for (std::size_t i = 0; i < seen.size() && i < 5; ++i)
        text += std::string(i ? "; " : ": ") + "one " + relativePlace(seen[i].position_m, state) +
                " at (" + f1(seen[i].position_m.x()) + ", " + f1(seen[i].position_m.y()) + "), " +
                (seen[i].moving ? "walking" : "standing");
      text += doubt + ".";
    }
    emit(st.skill == "count" ? "counted" : "detected", text, result);
  } else if (st.skill == "report") {
    const std::string text = fillReport(st.args["text"].get<std::string>(), report_.results);
    report_.reports.push_back(text);
    emit("report", text, {{"text", text}});
  }
}

void MissionExecutor::startStep() {
  const Step& st = steps_[static_cast<std::size_t>(step_)];
  const auto s = vehicle_.state();
  const WorldInfo& world = world_;
  VehicleSnapshot v = snapshot();
  const double expected = expectedDuration(st, world, v);
  step_started_s_ = vehicle_.time();
  step_deadline_s_ =
      step_started_s_ + params_.step_timeout_factor * expected + params_.step_timeout_extra_s;
  const std::string text = stepStartText(st, world);
  json call = st.args;
  call["skill"] = st.skill;
  emit("step_started", text, {{"path", st.path}, {"call", call}});
  phase_ = Phase::kNone;
  legs_.clear();
  land_after_legs_ = false;
  in_place_after_legs_ = false;
  const json& a = st.args;
  const bool needs_air =
      st.skill != "takeoff" && st.skill != "detect" && st.skill != "count" && st.skill != "report";
  if (needs_air && landed_) return failStep("the vehicle is landed; take off first");
  const double speed = a.contains("speed_mps") ? a["speed_mps"].get<double>() : 0.0;
  auto checked = [&](const Eigen::Vector3d& p) {
    const std::string why = world.checkTarget(p);
    if (!why.empty()) failStep(why);
    return why.empty();
  };
  if (st.skill == "takeoff") {
    if (!landed_) return failStep("the vehicle is already flying");
    home_ = Eigen::Vector3d(s.position_m.x(), s.position_m.y(), 0.0);
    frame_yaw_ = s.yaw_rad;
    planned_ = Eigen::Vector3d(s.position_m.x(), s.position_m.y(), a["altitude_m"].get<double>());
    startTakeoff(a["altitude_m"].get<double>());
  } else if (st.skill == "land") {
    startLanding(/*failsafe=*/false);
  } else if (st.skill == "goto") {
    const Eigen::Vector3d p = resolvePoint(a, world, v = planning());
    if (!checked(p)) return;
    legs_ = {planned_.emplace(p)};
  } else if (st.skill == "move") {
    // From where the steps before meant it to be, as the script was checked.
    const Eigen::Vector3d p = moveTarget(a, planning());
    if (!checked(p)) return;
    legs_ = {planned_.emplace(p)};
  } else if (st.skill == "fly_path") {
    VehicleSnapshot w = planning();
    for (long long l = 0; l < a["loop"].get<long long>(); ++l)
      for (const auto& wp : a["waypoints"]) {
        w.position_m = resolvePoint(wp, world, w);
        if (!checked(w.position_m)) return;
        legs_.push_back(w.position_m);
      }
    if (!legs_.empty()) planned_ = legs_.back();
  } else if (st.skill == "return_home") {
    legs_ = {Eigen::Vector3d(home_.x(), home_.y(), planning().position_m.z())};
    land_after_legs_ = true;
  } else if (st.skill == "turn" || st.skill == "hover" || st.skill == "scan") {
    // Busy in place, the camera looks where the step says: first out of the
    // way people were seen walking, so that nobody walks into it unseen.
    // Whoever is seen from the step's start, on the way aside too, is in the
    // scan (it ends when the sweep does).
    if (st.skill == "scan") {
      scan_start_s_ = vehicle_.time();
      scan_end_s_ = -1.0;
    }
    if (const auto aside = standAside(st)) {
      legs_ = {*aside};
      in_place_after_legs_ = true;
    } else {
      startInPlace(st);
    }
  } else {
    instantSkill(st);
  }
  if (!legs_.empty()) {
    leg_speed_ = speed;
    startFly(legs_.front(), leg_speed_);
  }
}

bool MissionExecutor::updateMotion() {
  const double t = vehicle_.time();
  switch (phase_) {
    case Phase::kNone:
      return false;
    case Phase::kClimb: {
      // A person coming into the column stops the climb; the autopilot moves
      // out of their way and the climb goes on once it is clear.
      const auto s = vehicle_.state();
      if (const auto threat = columnThreat(hold_point_.head<2>(), vehicle_.tracks(), t,
                                           params_.ground.climb_watch_s, params_.ground)) {
        vehicle_.setManualReference(std::nullopt);
        vehicle_.hold(s);
        phase_ = Phase::kGuard;
        clear_since_s_ = -1.0;
        emit("climb_stopped",
             "A person " + fixed(threat->distance_m, 1) +
                 " m away is coming: stopping the climb at " + f1(s.position_m.z()) +
                 " m and keeping out of their way.",
             {{"track_id", threat->track_id}, {"z_m", s.position_m.z()}});
        return false;
      }
      if (!updateClimb()) return false;
      hoverHere();
      return true;
    }
    case Phase::kTakeoffWait:
      return updateTakeoffWait();
    case Phase::kGuard:
      return updateGuard();
    case Phase::kLand:
      return updateLanding();
    case Phase::kFly:
      if (vehicle_.mode() != autopilot::Mode::kArrived) return false;
      legs_.erase(legs_.begin());
      if (!legs_.empty()) {
        startFly(legs_.front(), leg_speed_);
      } else if (land_after_legs_) {
        startLanding(/*failsafe=*/maneuver_ != Maneuver::kNone);
      } else if (in_place_after_legs_ && running()) {
        in_place_after_legs_ = false;
        startInPlace(steps_[static_cast<std::size_t>(step_)]);
      } else {
        hoverHere();
        return true;
      }
      return false;
    case Phase::kYaw:
      if (!updateYaw()) return false;
      vehicle_.setHeading(yaw_end_);
      vehicle_.setYawOverride(std::nullopt);
      if (running() && steps_[static_cast<std::size_t>(step_)].skill == "scan") scan_end_s_ = t;
      return true;
    case Phase::kWait:
      return t >= wait_until_s_;
  }
  return false;
}

void MissionExecutor::updateStep() {
  const double t = vehicle_.time();
  if (phase_ == Phase::kNone) return;
  const bool done = updateMotion();
  if (!done && running() && t > step_deadline_s_)
    return failStep("not done within " + f1(step_deadline_s_ - step_started_s_) + " s");
  if (!done) return;
  phase_ = Phase::kNone;
  finishStep();
  while (running() && phase_ == Phase::kNone) {
    if (step_ >= static_cast<int>(steps_.size())) {
      endMission(MissionStatus::kSucceeded, "");
      return;
    }
    startStep();
    if (running() && phase_ == Phase::kNone) finishStep();
  }
}

void MissionExecutor::reportFaults() {
  const std::vector<vehicle::Fault> now = vehicle_.faults();
  auto has = [](const std::vector<vehicle::Fault>& list, const std::string& code) {
    for (const auto& f : list)
      if (f.code == code) return true;
    return false;
  };
  for (const auto& f : now)
    if (!has(faults_, f.code)) emit("vehicle_fault", f.message, {{"fault", f.code}});
  for (const auto& f : faults_)
    if (!has(now, f.code))
      emit("vehicle_fault_cleared", "Cleared: " + f.message, {{"fault", f.code}});
  faults_ = now;
}

void MissionExecutor::checkSafety() {
  const auto s = vehicle_.state();
  const double t = vehicle_.time();
  SafetyInputs in;
  in.t_s = t;
  in.position_m = s.position_m;
  in.flying = !landed_;
  in.last_frame_s = vehicle_.lastFrameTime();
  const bool goal_flown =
      phase_ == Phase::kFly || (phase_ == Phase::kLand && (landing_.stage == LandStage::kApproach ||
                                                           landing_.stage == LandStage::kRetreat));
  in.planner_braking = goal_flown && !paused_ && vehicle_.mode() == autopilot::Mode::kBraking;
  for (const auto& tr : vehicle_.tracks())
    if (tr.status == perception::TrackStatus::kConfirmed && tr.class_id == perception::kClassPerson)
      in.people.push_back(tr.positionAt(t).head<2>());
  in.battery_percent = vehicle_.battery().percent;
  for (const SafetyEvent& e : monitor_.check(in)) applyFailsafe(e);
}

void MissionExecutor::applyFailsafe(const SafetyEvent& e) {
  json data = e.data;
  data["position"] = point(vehicle_.state().position_m);
  if (!e.raised) {
    std::string text = e.message;
    if (e.kind == Failsafe::kSensorDropout && paused_) {
      resume();
      if (running() || maneuver_ != Maneuver::kNone) text += " Resuming.";
    }
    emit("failsafe_cleared", text, data);
    return;
  }
  const FailsafeAction a = e.action;
  auto say = [&](const std::string& tail) { emit("failsafe", e.message + tail, data); };
  if (a == FailsafeAction::kReport) return say(".");
  if (landed_ && maneuver_ == Maneuver::kNone) {
    if (e.kind == Failsafe::kBatteryLow || e.kind == Failsafe::kBatteryCritical)
      return say("; no mission can start until it charges.");
    return say("; I am on the ground.");
  }
  // The mission ends with a reason that says what the failsafe did.
  std::string what = e.message;
  if (!what.empty()) what[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(what[0])));
  auto endMissionFor = [&](const std::string& tail) {
    if (running()) failStep(what + tail);
  };
  switch (a) {
    case FailsafeAction::kReport:
      break;
    case FailsafeAction::kHold: {
      if (e.kind == Failsafe::kSensorDropout) {
        say("; braking and hovering until they return.");
        pause();
        return;
      }
      if (maneuver_ != Maneuver::kNone && e.kind != Failsafe::kPlanner)
        return say(std::string("; going on ") +
                   (maneuver_ == Maneuver::kLand ? "landing." : "home."));
      const bool out = monitor_.outside(vehicle_.state().position_m) &&
                       (e.kind == Failsafe::kGeofence || e.kind == Failsafe::kAltitude);
      say(out ? "; braking and holding inside the limits." : "; braking and hovering.");
      maneuver_ = Maneuver::kNone;
      endMissionFor("");
      phase_ = Phase::kNone;
      legs_.clear();
      hoverHere();
      if (out) holdAt(monitor_.clampInside(vehicle_.reference().position_m));
      return;
    }
    case FailsafeAction::kReturnHome:
      if (maneuver_ != Maneuver::kNone)
        return say(maneuver_ == Maneuver::kLand ? "; going on landing." : "; going on home.");
      say("; returning home to land.");
      endMissionFor(", returning home");
      startManeuver(Maneuver::kReturnHome, what);
      return;
    case FailsafeAction::kLand:
      if (maneuver_ == Maneuver::kLand) return say("; going on landing.");
      say("; landing where I am.");
      endMissionFor(", landing");
      startManeuver(Maneuver::kLand, what);
      return;
  }
}

void MissionExecutor::holdAt(const Eigen::Vector3d& p) {
  autopilot::VehicleState at = vehicle_.state();
  at.position_m = p;
  at.velocity_mps.setZero();
  vehicle_.hold(at);
}

void MissionExecutor::pause() {
  paused_ = true;
  if (landed_) return;
  const auto s = vehicle_.state();
  if (phase_ == Phase::kClimb) {
    if (climb_target_z_ > 0.0)
      vehicle_.setManualReference(autopilot::Reference{
          Eigen::Vector3d(hold_point_.x(), hold_point_.y(), climb_z_), {0, 0, 0}, {0, 0, 0}, yaw_});
    return;
  }
  vehicle_.hold(s);
}

void MissionExecutor::resume() {
  paused_ = false;
  if (phase_ == Phase::kFly && !legs_.empty()) startFly(legs_.front(), leg_speed_);
  if (phase_ == Phase::kLand && landing_.stage != LandStage::kDescend) {
    landing_.stage = LandStage::kChoose;  // where to land is decided again on what is seen now
    landing_.next_choice_s = vehicle_.time();
  }
}

void MissionExecutor::startManeuver(Maneuver m, const std::string& why) {
  phase_ = Phase::kNone;
  legs_.clear();
  land_after_legs_ = false;
  if (landed_) {
    maneuver_ = Maneuver::kNone;
    return;
  }
  maneuver_ = m;
  maneuver_why_ = why;
  if (m == Maneuver::kLand) {
    startLanding(/*failsafe=*/true);
    return;
  }
  const auto s = vehicle_.state();
  const double z = std::max(s.position_m.z(), world_.min_altitude_m);
  legs_ = {Eigen::Vector3d(home_.x(), home_.y(), z)};
  land_after_legs_ = true;
  leg_speed_ = 0.0;
  startFly(legs_.front(), leg_speed_);
}

void MissionExecutor::updateManeuver() {
  if (!updateMotion()) return;
  const Maneuver m = maneuver_;
  maneuver_ = Maneuver::kNone;
  phase_ = Phase::kNone;
  const auto s = vehicle_.state();
  emit("landed",
       std::string(m == Maneuver::kReturnHome ? "Home: landed at " : "Landed at ") +
           pointText(s.position_m) + " (" + maneuver_why_ + ").",
       {{"position", point(s.position_m)}, {"reason", maneuver_why_}});
}

void MissionExecutor::finishStep() {
  const Step& st = steps_[static_cast<std::size_t>(step_)];
  const std::string text = stepDoneText(st, world_, vehicle_.state());
  emit("step_finished", text, {{"path", st.path}});
  ++report_.steps_done;
  ++step_;
}

void MissionExecutor::failStep(const std::string& reason) {
  const Step& st = steps_[static_cast<std::size_t>(step_)];
  emit("step_failed",
       "Step " + std::to_string(step_ + 1) + " (" + st.skill + ") failed: " + reason + ".",
       {{"path", st.path}, {"reason", reason}});
  endMission(MissionStatus::kFailed,
             "step " + std::to_string(step_ + 1) + " (" + st.skill + "): " + reason);
}

void MissionExecutor::endMission(MissionStatus status, const std::string& reason) {
  const bool was_moving = phase_ != Phase::kNone && !landed_;
  const auto s = vehicle_.state();
  if (status != MissionStatus::kSucceeded || was_moving) hoverHere();
  phase_ = Phase::kNone;
  legs_.clear();
  report_.status = status;
  report_.reason = reason;
  report_.ended_s = vehicle_.time();
  report_.distance_m += vehicle_.distanceFlown();
  const std::string where = landed_
                                ? "Landed at " + pointText(s.position_m) + "."
                                : "Hovering at " + pointText(vehicle_.reference().position_m) + ".";
  std::string summary;
  const std::string steps =
      std::to_string(report_.steps_done) + " of " + std::to_string(report_.steps_total) + " steps";
  switch (status) {
    case MissionStatus::kSucceeded:
      summary = "Mission complete: " + steps + " in " + f1(report_.ended_s - report_.started_s) +
                " s, " + f1(report_.distance_m) + " m flown. " + where;
      break;
    case MissionStatus::kFailed:
      summary = "Mission failed after " + steps + ": " + reason + ". Braked; " + where;
      break;
    case MissionStatus::kCancelled:
      summary = "Mission cancelled after " + steps + " (" + reason + "). Braked; " + where;
      break;
    case MissionStatus::kStopped:
      summary = "Emergency stop after " + steps + ".";
      break;
    default:
      break;
  }
  for (const auto& r : report_.reports) summary += " " + r;
  report_.summary = summary;
  step_ = std::min(step_, report_.steps_total);
  MissionEvent e;
  e.type = "mission_finished";
  e.t_s = vehicle_.time();
  e.mission_id = report_.id;
  e.message = summary;
  e.data = report_.toJson();
  out_.push_back(std::move(e));
}

void MissionExecutor::cancel(const std::string& why) {
  if (!running()) return;
  endMission(MissionStatus::kCancelled, why);
}

void MissionExecutor::emergencyStop() {
  const bool land = params_.estop_action == EstopAction::kLand && !landed_;
  if (running()) {
    endMission(MissionStatus::kStopped, "emergency stop");
  } else {
    maneuver_ = Maneuver::kNone;  // a failsafe's flight home stops too
    phase_ = Phase::kNone;
    legs_.clear();
    hoverHere();
  }
  if (landed_) {
    emit("estop", "Emergency stop: the vehicle is on the ground and stays there.");
    return;
  }
  if (land) {
    startManeuver(Maneuver::kLand, "after the emergency stop");
    emit("estop", "Emergency stop: braking, then landing where I am.");
  } else {
    emit("estop", "Emergency stop: braking and hovering at " +
                      pointText(vehicle_.reference().position_m) + ".");
  }
}

}  // namespace sf::skills
