#include "skills/sim_flight.hpp"

#include "planner_core/perception/sim_detector.hpp"

namespace sf::skills {

WorldInfo worldInfo(const sim::Scenario& s) {
  WorldInfo w;
  w.geofence = s.geofence;
  w.max_speed_mps = s.vehicle.max_speed_mps;
  for (const auto& l : s.landmarks) w.landmarks.push_back({l.name, l.position_m, l.description});
  return w;
}

perception::SimDetectorParams simDetectorParams(const sim::Scenario& scenario, std::uint64_t seed) {
  perception::SimDetectorParams dp;
  dp.edge_jitter_px = scenario.detector_noise.edge_jitter_px;
  dp.miss_rate = scenario.detector_noise.miss_rate;
  dp.false_positives_per_frame = scenario.detector_noise.false_positives_per_frame;
  dp.latency_frames = scenario.detector_noise.latency_frames;
  dp.seed = seed;
  return dp;
}

SimFlight::SimFlight(const sim::Scenario& scenario, const SimFlightOptions& options)
    : world_(scenario, options.seed), info_(worldInfo(scenario)) {
  auto detector =
      std::make_unique<perception::SimDetector>(simDetectorParams(scenario, options.seed));
  detector_ = detector.get();

  autopilot::AutopilotParams ap;
  ap.perception.use_global_map = false;
  ap.planner.limits.max_speed_mps = scenario.vehicle.max_speed_mps;
  ap.planner.limits.max_accel_mps2 = scenario.vehicle.max_accel_mps2;
  ap.planner.limits.radius_m = scenario.vehicle.radius_m;
  pilot_ = std::make_unique<autopilot::Autopilot>(ap, std::move(detector), scenario.geofence);

  is_person_.assign(world_.objects().size(), false);
  for (const auto& o : world_.objects()) is_person_[o.id] = o.cls == sim::ObjectClass::kPerson;

  sim::QuadState q = world_.uav();
  if (options.start_position_m || options.start_yaw_rad) {
    if (options.start_position_m) q.position_m = *options.start_position_m;
    if (options.start_yaw_rad) q.yaw_rad = *options.start_yaw_rad;
    q.velocity_mps.setZero();
    world_.setUav(q);
  }
  if (options.start_landed) {
    q.position_m.z() = 0.0;
    q.velocity_mps.setZero();
    world_.setUav(q);
  }
  state_ = {q.position_m, q.velocity_mps, q.yaw_rad};
  pilot_->setHeading(q.yaw_rad);
  pilot_->hold(state_, 0.0);
}

SimFlight::~SimFlight() = default;

void SimFlight::tick() {
  const double dt = period();
  const double t = world_.time();
  autopilot::Reference ref = manual_ ? *manual_ : pilot_->reference(t + dt);
  if (yaw_override_ && !manual_) ref.yaw_rad = *yaw_override_;
  const Eigen::Vector3d before = world_.uav().position_m;
  world_.step({ref.position_m, ref.velocity_mps, ref.accel_mps2, ref.yaw_rad}, dt);
  const sim::QuadState& q = world_.uav();
  if (camera_dropout_) {
    state_ = {q.position_m, q.velocity_mps, q.yaw_rad};
    events_.clear();
  } else {
    world_.captureFrame(capture_);
    detector_->setGroundTruth(capture_.frame.sequence, capture_.object_id, is_person_);
    state_ = {capture_.frame.T_world_camera.translation(), q.velocity_mps, q.yaw_rad};
    events_ = pilot_->step(capture_.frame, state_);
    last_frame_s_ = world_.time();
  }

  distance_m_ += (q.position_m - before).norm();
  const sim::Clearance c = world_.clearance();
  if (!world_.people().empty())
    min_person_clearance_m_ = std::min(min_person_clearance_m_, c.to_people_m);
  collided_ |= c.collision();
}

void SimFlight::gust(const Eigen::Vector3d& v) {
  sim::QuadState q = world_.uav();
  q.velocity_mps = v;
  world_.setUav(q);
}

}  // namespace sf::skills
