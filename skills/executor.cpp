#include "skills/executor.hpp"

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
  }
  return "?";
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
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}
}  // namespace

MissionExecutor::MissionExecutor(SimFlight& flight, const ExecutorParams& params)
    : flight_(flight), params_(params) {
  const auto s = flight_.state();
  landed_ = s.position_m.z() < 0.1;
  home_ = Eigen::Vector3d(s.position_m.x(), s.position_m.y(), 0.0);
  if (landed_) {
    hold_point_ = s.position_m;
    hold_point_.z() = 0.0;
    flight_.setManualReference(autopilot::Reference{hold_point_, {0, 0, 0}, {0, 0, 0}, s.yaw_rad});
  }
}

VehicleSnapshot MissionExecutor::snapshot() const {
  const auto s = flight_.state();
  VehicleSnapshot v;
  v.flying = !landed_;
  v.position_m = s.position_m;
  if (landed_) v.position_m.z() = 0.0;
  v.yaw_rad = s.yaw_rad;
  v.home_m = home_;
  return v;
}

void MissionExecutor::emit(const std::string& type, const std::string& message, json data) {
  MissionEvent e;
  e.type = type;
  e.t_s = flight_.time();
  if (running()) e.mission_id = report_.id;  // later events are about no mission
  if (running() && step_ >= 0 && step_ < static_cast<int>(steps_.size())) {
    e.step = step_;
    e.skill = steps_[static_cast<std::size_t>(step_)].skill;
  }
  e.message = message;
  e.data = std::move(data);
  out_.push_back(std::move(e));
}

bool MissionExecutor::start(const std::string& id, const std::vector<Step>& steps) {
  if (running() || estop_landing_ || steps.empty()) return false;
  report_ = {};
  report_.id = id;
  report_.status = MissionStatus::kRunning;
  report_.steps_total = static_cast<int>(steps.size());
  report_.started_s = flight_.time();
  report_.distance_m = -flight_.distanceFlown();  // completed at the end
  steps_ = steps;
  step_ = -1;
  scan_start_s_ = scan_end_s_ = -1.0;
  VehicleSnapshot v = snapshot();
  double expected = 0.0;
  for (const Step& s : steps_) expected += expectedDuration(s, flight_.info(), v);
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
  flight_.tick();
  memory_.update(flight_.pilot().perception().tracker().tracks(), flight_.time());
  const auto state = flight_.state();
  for (const autopilot::Event& e : flight_.lastEvents()) {
    const std::string text = autopilotEventText(e, state, flight_.pilot());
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
      pending_brake_ = {autopilot::to_string(e.type), text, data, flight_.time()};
      continue;
    }
    if (e.type == autopilot::EventType::kResumed && pending_brake_) {
      pending_brake_.reset();
      continue;
    }
    emit(autopilot::to_string(e.type), text, data);
  }
  if (pending_brake_ && flight_.time() - pending_brake_->t_s >= 0.5) {
    emit(pending_brake_->type, pending_brake_->message, pending_brake_->data);
    pending_brake_.reset();
  }
  if (estop_landing_ && updateClimb()) {
    estop_landing_ = false;
    landed_ = true;
    emit("landed", "Landed after the emergency stop.", {{"position", point(state.position_m)}});
  }
  if (running()) updateStep();
  std::vector<MissionEvent> out;
  out.swap(out_);
  return out;
}

void MissionExecutor::hoverHere() {
  const auto s = flight_.state();
  flight_.setYawOverride(std::nullopt);
  if (landed_) {
    hold_point_ = s.position_m;
    hold_point_.z() = 0.0;
    flight_.setManualReference(autopilot::Reference{hold_point_, {0, 0, 0}, {0, 0, 0}, s.yaw_rad});
    return;
  }
  flight_.pilot().setHeading(s.yaw_rad);
  flight_.pilot().hold(s, flight_.time());
  flight_.setManualReference(std::nullopt);
  flight_.setYawOverride(std::nullopt);
}

void MissionExecutor::startClimb(double z_target) {
  const auto s = flight_.state();
  flight_.pilot().hold(s, flight_.time());  // no goal: the climb is flown by the executor
  hold_point_ = s.position_m;
  climb_z_ = s.position_m.z();
  climb_target_z_ = z_target;
  yaw_ = s.yaw_rad;
  phase_ = Phase::kClimb;
}

bool MissionExecutor::updateClimb() {
  const double dt = flight_.period();
  const double dz = climb_target_z_ - climb_z_;
  const double step = params_.climb_speed_mps * dt;
  double vz = 0.0;
  if (std::abs(dz) <= step) {
    climb_z_ = climb_target_z_;
  } else {
    climb_z_ += dz > 0 ? step : -step;
    vz = dz > 0 ? params_.climb_speed_mps : -params_.climb_speed_mps;
  }
  flight_.setManualReference(autopilot::Reference{
      Eigen::Vector3d(hold_point_.x(), hold_point_.y(), climb_z_), {0, 0, vz}, {0, 0, 0}, yaw_});
  const auto s = flight_.state();
  const bool landing = climb_target_z_ <= 0.0;
  return climb_z_ == climb_target_z_ && std::abs(s.velocity_mps.z()) < 0.1 &&
         (landing ? s.position_m.z() < 0.08 : std::abs(s.position_m.z() - climb_target_z_) < 0.05);
}

void MissionExecutor::startFly(const Eigen::Vector3d& target, double speed) {
  flight_.setManualReference(std::nullopt);
  flight_.pilot().setGoal(target, flight_.time(), speed);
  braking_since_s_ = -1.0;
  phase_ = Phase::kFly;
}

void MissionExecutor::startYaw(double delta) {
  // The autopilot keeps the position (and moves out of people's way); the
  // executor only turns the heading.
  const auto s = flight_.state();
  flight_.pilot().hold(s, flight_.time());
  flight_.setManualReference(std::nullopt);
  yaw_ = s.yaw_rad;
  yaw_end_ = s.yaw_rad + delta;
  yaw_step_ = (delta >= 0 ? 1.0 : -1.0) * params_.yaw_rate_radps * flight_.period();
  phase_ = Phase::kYaw;
}

bool MissionExecutor::updateYaw() {
  if (std::abs(yaw_end_ - yaw_) <= std::abs(yaw_step_))
    yaw_ = yaw_end_;
  else
    yaw_ += yaw_step_;
  flight_.setYawOverride(yaw_);
  const double err = std::remainder(flight_.state().yaw_rad - yaw_end_, 2 * std::numbers::pi);
  return yaw_ == yaw_end_ && std::abs(err) < 3.0 * kDeg;
}

void MissionExecutor::instantSkill(const Step& st) {
  const double t = flight_.time();
  if (st.skill == "detect" || st.skill == "count") {
    const std::string cls = st.args["class"].get<std::string>();
    const int class_id = 0;  // person: the only class the detectors report
    const bool scanned = scan_end_s_ >= report_.started_s && scan_start_s_ >= 0;
    const auto seen = scanned ? memory_.seenBetween(class_id, scan_start_s_, scan_end_s_)
                              : memory_.seenBetween(class_id, report_.started_s, t);
    json objs = json::array();
    for (const auto& o : seen)
      objs.push_back({{"x_m", o.position_m.x()},
                      {"y_m", o.position_m.y()},
                      {"speed_mps", o.velocity_mps.norm()},
                      {"moving", o.moving},
                      {"last_seen_s", o.last_seen_s}});
    json result = {{"class", cls},
                   {"count", seen.size()},
                   {"objects", objs},
                   {"source", scanned ? "last scan" : "seen during this mission"}};
    if (st.args.contains("as")) report_.results[st.args["as"].get<std::string>()] = result;
    std::string text;
    if (st.skill == "count") {
      text = "I count " + countText(seen.size(), cls) +
             (scanned ? " in the scan." : " so far on this mission.");
    } else {
      text = "I see " + countText(seen.size(), cls);
      const auto state = flight_.state();
      for (std::size_t i = 0; i < seen.size() && i < 5; ++i)
        text += std::string(i ? "; " : ": ") + "one " + relativePlace(seen[i].position_m, state) +
                " at (" + f1(seen[i].position_m.x()) + ", " + f1(seen[i].position_m.y()) + "), " +
                (seen[i].moving ? "walking" : "standing");
      text += ".";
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
  const auto s = flight_.state();
  const WorldInfo& world = flight_.info();
  VehicleSnapshot v = snapshot();
  const double expected = expectedDuration(st, world, v);
  step_started_s_ = flight_.time();
  step_deadline_s_ =
      step_started_s_ + params_.step_timeout_factor * expected + params_.step_timeout_extra_s;
  const std::string text = stepStartText(st, world);
  json call = st.args;
  call["skill"] = st.skill;
  emit("step_started", text, {{"path", st.path}, {"call", call}});
  phase_ = Phase::kNone;
  legs_.clear();
  land_after_legs_ = false;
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
    landed_ = false;
    startClimb(a["altitude_m"].get<double>());
  } else if (st.skill == "land") {
    startClimb(0.0);
  } else if (st.skill == "goto") {
    const Eigen::Vector3d p = resolvePoint(a, world, v = snapshot());
    if (!checked(p)) return;
    legs_ = {p};
  } else if (st.skill == "move") {
    const Eigen::Vector3d p = moveTarget(a, snapshot());
    if (!checked(p)) return;
    legs_ = {p};
  } else if (st.skill == "fly_path") {
    VehicleSnapshot w = snapshot();
    for (long long l = 0; l < a["loop"].get<long long>(); ++l)
      for (const auto& wp : a["waypoints"]) {
        w.position_m = resolvePoint(wp, world, w);
        if (!checked(w.position_m)) return;
        legs_.push_back(w.position_m);
      }
  } else if (st.skill == "return_home") {
    legs_ = {Eigen::Vector3d(home_.x(), home_.y(), s.position_m.z())};
    land_after_legs_ = true;
  } else if (st.skill == "turn") {
    const double delta = a.contains("yaw_deg")
                             ? a["yaw_deg"].get<double>() * kDeg
                             : std::remainder(a["heading_deg"].get<double>() * kDeg - s.yaw_rad,
                                              2 * std::numbers::pi);
    startYaw(delta);
  } else if (st.skill == "hover") {
    hoverHere();
    wait_until_s_ = flight_.time() + a["duration_s"].get<double>();
    phase_ = Phase::kWait;
  } else if (st.skill == "scan") {
    scan_start_s_ = flight_.time();
    scan_end_s_ = -1.0;
    startYaw(a["sweep_deg"].get<double>() * kDeg);
  } else {
    instantSkill(st);
  }
  if (!legs_.empty()) {
    leg_speed_ = speed;
    startFly(legs_.front(), leg_speed_);
  }
}

void MissionExecutor::updateStep() {
  const double t = flight_.time();
  bool done = false;
  switch (phase_) {
    case Phase::kNone:
      return;
    case Phase::kClimb:
      if (updateClimb()) {
        if (climb_target_z_ <= 0.0) {
          landed_ = true;
          hoverHere();  // on the floor
        } else {
          hoverHere();
        }
        done = true;
      }
      break;
    case Phase::kFly: {
      auto& pilot = flight_.pilot();
      if (pilot.mode() == autopilot::Mode::kArrived) {
        legs_.erase(legs_.begin());
        if (!legs_.empty()) {
          startFly(legs_.front(), leg_speed_);
        } else if (land_after_legs_) {
          startClimb(0.0);
        } else {
          hoverHere();
          done = true;
        }
        break;
      }
      if (pilot.mode() == autopilot::Mode::kBraking) {
        if (braking_since_s_ < 0) braking_since_s_ = t;
        if (t - braking_since_s_ >= params_.no_safe_timeout_s)
          return failStep("no safe trajectory for " + f1(params_.no_safe_timeout_s) +
                          " s: the way is blocked");
      } else {
        braking_since_s_ = -1.0;
      }
      break;
    }
    case Phase::kYaw:
      if (updateYaw()) {
        flight_.pilot().setHeading(yaw_end_);
        flight_.setYawOverride(std::nullopt);
        if (steps_[static_cast<std::size_t>(step_)].skill == "scan") scan_end_s_ = t;
        done = true;
      }
      break;
    case Phase::kWait:
      done = t >= wait_until_s_;
      break;
  }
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

void MissionExecutor::finishStep() {
  const Step& st = steps_[static_cast<std::size_t>(step_)];
  const std::string text = stepDoneText(st, flight_.info(), flight_.state());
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
  const auto s = flight_.state();
  if (status != MissionStatus::kSucceeded || was_moving) hoverHere();
  phase_ = Phase::kNone;
  legs_.clear();
  report_.status = status;
  report_.reason = reason;
  report_.ended_s = flight_.time();
  report_.distance_m += flight_.distanceFlown();
  const std::string where =
      landed_
          ? "Landed at " + pointText(s.position_m) + "."
          : "Hovering at " + pointText(flight_.pilot().reference(flight_.time()).position_m) + ".";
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
  e.t_s = flight_.time();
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
    hoverHere();
  }
  if (landed_) {
    emit("estop", "Emergency stop: the vehicle is on the ground and stays there.");
    return;
  }
  if (land) {
    startClimb(0.0);
    phase_ = Phase::kNone;
    estop_landing_ = true;
    emit("estop", "Emergency stop: braking, then landing where I am.");
  } else {
    emit("estop", "Emergency stop: braking and hovering at " +
                      pointText(flight_.pilot().reference(flight_.time()).position_m) + ".");
  }
}

}  // namespace sf::skills
