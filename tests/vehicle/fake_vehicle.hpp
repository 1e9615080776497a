#pragma once
// A Vehicle without a simulator, for testing what flies it (the executor's
// sequencing, its failsafes) on its own: it tracks a manual reference exactly,
// flies straight to a goal at a constant speed, holds where it is told, and
// perceives nothing unless a test says so. Faults are switches: a blocked way
// (the autopilot brakes and makes no progress), a camera that delivers no
// frames, a battery at any charge. Deterministic: time advances one period per
// tick.

#include "vehicle/vehicle.hpp"

#include "planner_core/perception/local_map.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace sf::vehicle {

class FakeVehicle final : public Vehicle {
 public:
  explicit FakeVehicle(Site site, const Eigen::Vector3d& start_m = Eigen::Vector3d::Zero(),
                       double period_s = 0.05)
      : site_(std::move(site)), period_s_(period_s), map_(perception::LocalMapParams{}) {
    state_.position_m = start_m;
    hold_ = start_m;
  }

  // --- Vehicle ---
  void tick() override {
    t_s_ += period_s_;
    const Eigen::Vector3d before = state_.position_m;
    if (manual_) {
      state_.position_m = manual_->position_m;
      state_.yaw_rad = manual_->yaw_rad;
    } else if (goal_ && stalled_) {
      mode_ = autopilot::Mode::kFlying;  // a plan that holds where it is: flying, no progress
    } else if (goal_ && !blocked_) {
      const Eigen::Vector3d to = *goal_ - state_.position_m;
      const double speed = goal_speed_mps_ > 0 ? goal_speed_mps_ : site_.max_speed_mps;
      const double step = speed * period_s_;
      if (to.norm() <= step) {
        state_.position_m = *goal_;
        mode_ = autopilot::Mode::kArrived;
      } else {
        state_.position_m += to.normalized() * step;
        mode_ = autopilot::Mode::kFlying;
      }
    } else if (goal_ && blocked_) {
      mode_ = autopilot::Mode::kBraking;  // no safe trajectory: braking, no progress
    } else {
      state_.position_m = hold_;
    }
    if (!manual_) state_.yaw_rad = yaw_override_.value_or(heading_rad_);
    state_.velocity_mps = (state_.position_m - before) / period_s_;
    distance_m_ += (state_.position_m - before).norm();
    if (!camera_dropout_) last_frame_s_ = t_s_;
    if (armed_)
      battery_percent_ = std::max(0.0, battery_percent_ - drain_percent_per_s_ * period_s_);
    events_.swap(next_events_);
    next_events_.clear();
    ++ticks_;
  }
  double time() const override { return t_s_; }
  double period() const override { return period_s_; }
  autopilot::VehicleState state() const override { return state_; }
  double lastFrameTime() const override { return last_frame_s_; }
  double distanceFlown() const override { return distance_m_; }
  BatteryState battery() const override { return {battery_percent_, armed_ ? 100.0 : 0.0, true}; }
  const Site& site() const override { return site_; }
  void setGoal(const Eigen::Vector3d& goal_m, double max_speed_mps = 0.0) override {
    goal_ = goal_m;
    goal_speed_mps_ = max_speed_mps;
    mode_ = autopilot::Mode::kFlying;
    commands_.push_back("goal");
  }
  void hold(const autopilot::VehicleState& at) override {
    goal_.reset();
    hold_ = at.position_m;
    mode_ = autopilot::Mode::kIdle;
    commands_.push_back("hold");
  }
  void setHeading(double yaw_rad) override { heading_rad_ = yaw_rad; }
  void setManualReference(const std::optional<autopilot::Reference>& ref) override {
    manual_ = ref;
  }
  void setYawOverride(const std::optional<double>& yaw_rad) override { yaw_override_ = yaw_rad; }
  void setArmed(bool armed) override {
    if (armed != armed_) commands_.push_back(armed ? "arm" : "disarm");
    armed_ = armed;
  }
  autopilot::Mode mode() const override { return mode_; }
  autopilot::Reference reference() const override {
    autopilot::Reference r;
    r.position_m = manual_ ? manual_->position_m : goal_ ? state_.position_m : hold_;
    r.yaw_rad = state_.yaw_rad;
    return r;
  }
  std::optional<Eigen::Vector3d> goal() const override { return goal_; }
  const geometry::UniformBspline& trajectory() const override { return curve_; }
  const geometry::UniformBspline& searchTrajectory() const override { return curve_; }
  const std::vector<perception::Track>& tracks() const override { return tracks_; }
  const std::vector<planning::MovingObstacle>& predictedObstacles() const override {
    return obstacles_;
  }
  const perception::LocalMap& localMap() const override { return map_; }
  const std::vector<autopilot::Event>& events() const override { return events_; }
  std::vector<Fault> faults() const override { return faults_; }

  // --- what a test sets ---
  /// The way to the goal is blocked: the autopilot brakes and gets no nearer.
  void setBlocked(bool on) { blocked_ = on; }
  void setStalled(bool on) { stalled_ = on; }
  void setCameraDropout(bool on) { camera_dropout_ = on; }
  void setBatteryPercent(double p) { battery_percent_ = p; }
  /// Charge used per second while armed.
  void setDrain(double percent_per_s) { drain_percent_per_s_ = percent_per_s; }
  /// An autopilot event delivered by the next tick.
  void pushEvent(const autopilot::Event& e) { next_events_.push_back(e); }
  void setTracks(std::vector<perception::Track> tracks) { tracks_ = std::move(tracks); }
  void setFaults(std::vector<Fault> faults) { faults_ = std::move(faults); }

  // --- what a test reads ---
  bool armed() const { return armed_; }
  /// "goal", "hold", "arm", "disarm" in the order they were given.
  const std::vector<std::string>& commands() const { return commands_; }
  bool manual() const { return manual_.has_value(); }
  long ticks() const { return ticks_; }

 private:
  Site site_;
  double period_s_;
  double t_s_ = 0.0;
  autopilot::VehicleState state_;
  autopilot::Mode mode_ = autopilot::Mode::kIdle;
  std::optional<Eigen::Vector3d> goal_;
  double goal_speed_mps_ = 0.0;
  Eigen::Vector3d hold_ = Eigen::Vector3d::Zero();
  double heading_rad_ = 0.0;
  std::optional<autopilot::Reference> manual_;
  std::optional<double> yaw_override_;
  bool armed_ = false, blocked_ = false, stalled_ = false, camera_dropout_ = false;
  double last_frame_s_ = 0.0, distance_m_ = 0.0;
  double battery_percent_ = 100.0, drain_percent_per_s_ = 0.0;
  std::vector<autopilot::Event> events_, next_events_;
  std::vector<perception::Track> tracks_;
  std::vector<planning::MovingObstacle> obstacles_;
  geometry::UniformBspline curve_;
  perception::LocalMap map_;
  std::vector<std::string> commands_;
  std::vector<Fault> faults_;
  long ticks_ = 0;
};

}  // namespace sf::vehicle
