#include "vehicle/sim_vehicle.hpp"

#include "planner_core/perception/udepth_detector.hpp"

namespace sf::vehicle {

Site siteOf(const sim::Scenario& s) {
  Site site;
  site.geofence = s.geofence;
  site.max_speed_mps = s.vehicle.max_speed_mps;
  for (const auto& l : s.landmarks) site.landmarks.push_back({l.name, l.position_m, l.description});
  return site;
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

const char* to_string(SimDetectorKind k) {
  switch (k) {
    case SimDetectorKind::kSim:
      return "sim";
    case SimDetectorKind::kSimRealistic:
      return "sim-realistic";
    case SimDetectorKind::kUDepth:
      return "udepth";
  }
  return "?";
}

std::optional<SimDetectorKind> simDetectorKindFromString(std::string_view name) {
  for (SimDetectorKind k :
       {SimDetectorKind::kSim, SimDetectorKind::kSimRealistic, SimDetectorKind::kUDepth})
    if (name == to_string(k)) return k;
  return std::nullopt;
}

std::unique_ptr<perception::Detector> makeSimDetector(SimDetectorKind kind,
                                                      const sim::Scenario& scenario,
                                                      std::uint64_t seed) {
  switch (kind) {
    case SimDetectorKind::kUDepth:
      return std::make_unique<perception::UDepthDetector>();
    case SimDetectorKind::kSimRealistic:
      return std::make_unique<perception::SimDetector>(
          perception::realisticSimDetectorParams(seed));
    case SimDetectorKind::kSim:
      break;
  }
  return std::make_unique<perception::SimDetector>(simDetectorParams(scenario, seed));
}

std::vector<perception::TruthClass> truthClasses(const sim::World& world) {
  std::vector<perception::TruthClass> c;
  for (const auto& o : world.objects()) {
    if (o.id >= c.size()) c.resize(o.id + 1u, perception::TruthClass::kNone);
    switch (o.cls) {
      case sim::ObjectClass::kPerson:
        c[o.id] = perception::TruthClass::kPerson;
        break;
      case sim::ObjectClass::kPillar:
        c[o.id] = perception::TruthClass::kLookalike;
        break;
      case sim::ObjectClass::kWall:
      case sim::ObjectClass::kBox:
        c[o.id] = perception::TruthClass::kStructure;
        break;
      case sim::ObjectClass::kFloor:
        c[o.id] = perception::TruthClass::kFloor;
        break;
      case sim::ObjectClass::kNone:
        break;
    }
  }
  return c;
}

void feedGroundTruth(perception::Detector& detector, const sim::CameraCapture& capture,
                     const std::vector<perception::TruthClass>& classes) {
  if (auto* d = dynamic_cast<perception::SimDetector*>(&detector))
    d->setGroundTruth(capture.frame.sequence, capture.object_id, capture.frame.depth_mm, classes);
}

SimVehicle::SimVehicle(const sim::Scenario& scenario, const SimVehicleOptions& options)
    : world_(scenario, options.seed), site_(siteOf(scenario)), battery_(options.battery) {
  std::unique_ptr<perception::Detector> detector =
      options.sim_detector_params && options.detector != SimDetectorKind::kUDepth
          ? std::make_unique<perception::SimDetector>(*options.sim_detector_params)
          : makeSimDetector(options.detector, scenario, options.seed);
  sim_detector_ = dynamic_cast<perception::SimDetector*>(detector.get());
  autopilot::AutopilotParams ap = options.autopilot;
  ap.perception.use_global_map = false;
  ap.planner.limits.max_speed_mps = scenario.vehicle.max_speed_mps;
  ap.planner.limits.max_accel_mps2 = scenario.vehicle.max_accel_mps2;
  ap.planner.limits.radius_m = scenario.vehicle.radius_m;
  pilot_ = std::make_unique<autopilot::Autopilot>(ap, std::move(detector), scenario.geofence);

  truth_classes_ = truthClasses(world_);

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
  if (options.goal_m) {
    pilot_->setGoal(*options.goal_m, 0.0);
  } else {
    pilot_->setHeading(q.yaw_rad);
    pilot_->hold(state_, 0.0);
  }
}

SimVehicle::~SimVehicle() = default;

void SimVehicle::setGoal(const Eigen::Vector3d& goal_m, double max_speed_mps) {
  pilot_->setGoal(goal_m, time(), max_speed_mps);
}

void SimVehicle::hold(const autopilot::VehicleState& at) {
  pilot_->hold(at, time());
}

void SimVehicle::setHeading(double yaw_rad) {
  pilot_->setHeading(yaw_rad);
}

double SimVehicle::facingYaw() const {
  if (yaw_override_) return *yaw_override_;
  // On the ground, or climbing with the autopilot not looking round, the yaw.
  if (!armed_ || !pilot_->params().look_around) return state_.yaw_rad;
  return pilot_->facingYaw();
}

void SimVehicle::setManualReference(const std::optional<autopilot::Reference>& ref) {
  manual_ = ref;
  pilot_->setEvasionEnabled(!ref);
}

const std::vector<perception::Track>& SimVehicle::tracks() const {
  return pilot_->perception().tracker().tracks();
}

std::vector<Eigen::Vector3d> SimVehicle::wayOut() const {
  std::vector<Eigen::Vector3d> out;
  for (const auto& q : pilot_->wayOut(time())) out.push_back(q.p);
  return out;
}

const perception::LocalMap& SimVehicle::localMap() const {
  return pilot_->perception().localMap();
}

void SimVehicle::tick() {
  const double dt = period();
  const double t = world_.time();
  autopilot::Reference ref = manual_ ? *manual_ : pilot_->reference(t + dt);
  if (yaw_override_ && !manual_) ref.yaw_rad = *yaw_override_;
  const Eigen::Vector3d before = world_.uav().position_m;
  // The reference is in the odometry's frame; the controller flies it on the estimate.
  world_.setVisualOdometry(!camera_dropout_);
  world_.step(
      world_.odometry().toWorld({ref.position_m, ref.velocity_mps, ref.accel_mps2, ref.yaw_rad}),
      dt);
  const sim::QuadState& q = world_.uav();
  if (camera_dropout_) {
    const sim::QuadState e = world_.estimatedState();  // dead reckoning
    state_ = {e.position_m, e.velocity_mps, e.yaw_rad};
    events_.clear();
  } else {
    world_.captureFrame(capture_);
    if (sim_detector_)
      sim_detector_->setGroundTruth(capture_.frame.sequence, capture_.object_id,
                                    capture_.frame.depth_mm, truth_classes_);
    const sim::QuadState& e = capture_.estimate;
    state_ = {e.position_m, e.velocity_mps, e.yaw_rad};
    events_ = pilot_->step(capture_.frame, state_);
    last_frame_s_ = world_.time();
  }
  battery_.update(dt, armed_, q.velocity_mps.norm());

  distance_m_ += (q.position_m - before).norm();
  const sim::Clearance c = world_.clearance();
  if (!world_.people().empty())
    min_person_clearance_m_ = std::min(min_person_clearance_m_, c.to_people_m);
  collided_ |= c.collision();
}

std::vector<Fault> SimVehicle::faults() const {
  std::vector<Fault> f;
  if (camera_dropout_) f.push_back({"camera_dropout", "The depth camera delivers no frames."});
  return f;
}

void SimVehicle::gust(const Eigen::Vector3d& v) {
  sim::QuadState q = world_.uav();
  q.velocity_mps = v;
  world_.setUav(q);
}

}  // namespace sf::vehicle
