#include "bench/flight.hpp"

#include "planner_core/perception/sim_detector.hpp"
#include "planner_core/perception/udepth_detector.hpp"
#include "planner_core/util/rng.hpp"
#include "skills/sim_flight.hpp"

#include <cmath>

namespace sf::bench {

sim::Scenario varied(const sim::Scenario& s, std::uint64_t seed) {
  sim::Scenario out = s;
  util::Rng rng(util::deriveSeed(seed, 0, 11));
  for (auto& p : out.people) p.phase = rng.uniform();
  const double r = 0.3 * std::sqrt(rng.uniform()), a = rng.uniform(0, 6.283185307179586);
  out.start.position_m += Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0);
  return out;
}

FlightResult fly(const sim::Scenario& scenario, const FlightOptions& options,
                 const FrameObserver& observer) {
  FlightResult r;
  sim::World world(scenario, options.seed);
  std::unique_ptr<perception::Detector> detector;
  perception::SimDetector* sim_detector = nullptr;
  if (options.udepth) {
    detector = std::make_unique<perception::UDepthDetector>();
  } else {
    auto d = std::make_unique<perception::SimDetector>(
        skills::simDetectorParams(scenario, options.seed));
    sim_detector = d.get();
    detector = std::move(d);
  }
  autopilot::AutopilotParams ap = options.autopilot;
  ap.static_baseline = options.static_baseline;
  ap.perception.use_global_map = false;  // off the flight loop, and not needed to fly
  ap.planner.limits.max_speed_mps = scenario.vehicle.max_speed_mps;
  ap.planner.limits.max_accel_mps2 = scenario.vehicle.max_accel_mps2;
  ap.planner.limits.radius_m = scenario.vehicle.radius_m;
  autopilot::Autopilot pilot(ap, std::move(detector), scenario.geofence);
  std::vector<bool> is_person(world.objects().size(), false);
  for (const auto& o : world.objects()) is_person[o.id] = o.cls == sim::ObjectClass::kPerson;

  const Eigen::Vector3d goal = options.goal.value_or(
      scenario.goal_m.value_or(scenario.start.position_m + Eigen::Vector3d(5, 0, 0)));
  const double straight = (goal - scenario.start.position_m).norm();
  const double time_limit = 3.0 * straight / scenario.vehicle.max_speed_mps + 10.0;
  const double dt = 1.0 / scenario.camera.rate_hz;
  pilot.setGoal(goal, 0.0);

  sim::CameraCapture cap;
  double slow_since = -1.0, dist_sum = 0.0;
  Eigen::Vector3d last_p = world.uav().position_m;
  while (world.time() < time_limit) {
    const double t = world.time();
    const autopilot::Reference ref = pilot.reference(t + dt);
    world.step({ref.position_m, ref.velocity_mps, ref.accel_mps2, ref.yaw_rad}, dt);
    world.captureFrame(cap);
    if (sim_detector) sim_detector->setGroundTruth(cap.frame.sequence, cap.object_id, is_person);
    const sim::QuadState& q = world.uav();
    const auto events =
        pilot.step(cap.frame, {cap.frame.T_world_camera.translation(), q.velocity_mps, q.yaw_rad});
    ++r.frames;
    r.perception_ms.push_back(pilot.lastTimings().perception_ms);
    if (pilot.lastTimings().planned) r.planning_ms.push_back(pilot.lastTimings().planning_ms);
    r.events.insert(r.events.end(), events.begin(), events.end());
    if (observer) observer(world, pilot, events);

    r.path_length_m += (q.position_m - last_p).norm();
    last_p = q.position_m;
    const sim::Clearance c = world.clearance();
    r.min_person_clearance_m = std::min(r.min_person_clearance_m, c.to_people_m);
    r.min_static_clearance_m = std::min(r.min_static_clearance_m, c.to_static_m);
    dist_sum += c.to_people_m + scenario.vehicle.radius_m;
    if (c.collision()) {
      r.collision = true;
      break;
    }
    const bool at_goal = (q.position_m - goal).norm() <= 0.3;
    if (at_goal) {
      r.reached = true;
      r.time_to_goal_s = world.time();
      break;
    }
    if (q.velocity_mps.norm() < 0.05) {
      if (slow_since < 0) slow_since = world.time();
      if (world.time() - slow_since >= 3.0) {
        r.freeze = true;
        break;
      }
    } else {
      slow_since = -1.0;
    }
  }
  if (!r.reached && !r.collision && world.time() >= time_limit) r.freeze = true;
  r.sim_s = world.time();
  r.mean_person_distance_m = r.frames ? dist_sum / r.frames : 0.0;
  if (scenario.people.empty()) r.min_person_clearance_m = r.mean_person_distance_m = 0.0;
  return r;
}

}  // namespace sf::bench
