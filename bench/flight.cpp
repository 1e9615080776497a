#include "bench/flight.hpp"

#include "planner_core/geometry/box.hpp"
#include "planner_core/util/rng.hpp"
#include "vehicle/sim_vehicle.hpp"

#include "sim/pedestrian.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace sf::bench {

sim::Scenario varied(const sim::Scenario& s, std::uint64_t seed) {
  sim::Scenario out = s;
  util::Rng rng(util::deriveSeed(seed, 0, 11));
  // A person alone starts anywhere on their cycle; a group is shifted by one
  // time, its first member's random phase, so that it keeps walking in step.
  std::map<std::string, double> group_shift_s;
  for (auto& p : out.people) {
    const double u = rng.uniform();
    if (p.group.empty()) {
      p.phase = u;
      continue;
    }
    const double cycle = sim::PedestrianPath(p, sim::BodyParams{}).cycleTime();
    if (cycle <= 0.0) continue;
    const double shift_s = group_shift_s.emplace(p.group, u * cycle).first->second;
    p.phase = std::fmod(p.phase + shift_s / cycle, 1.0);
  }
  const double r = 0.3 * std::sqrt(rng.uniform()), a = rng.uniform(0, 6.283185307179586);
  // Moved toward a wall no farther than leaves 0.1 m between it and the body: a
  // vehicle set down touching a wall is not a start anyone would make.
  const Eigen::Vector3d offset(r * std::cos(a), r * std::sin(a), 0.0);
  const double keep = s.vehicle.radius_m + 0.1;
  for (int k = 0; k <= 10; ++k) {
    const Eigen::Vector3d p = s.start.position_m + offset * (1.0 - 0.1 * k);
    const bool clear = std::all_of(s.statics.begin(), s.statics.end(), [&](const auto& o) {
      return geometry::distance(o.box, p) >= keep;
    });
    if (clear || k == 10) {
      out.start.position_m = p;
      break;
    }
  }
  return out;
}

FlightResult fly(const sim::Scenario& scenario, const FlightOptions& options,
                 const FrameObserver& observer) {
  FlightResult r;
  vehicle::SimVehicleOptions vo;
  vo.seed = options.seed;
  vo.start_landed = false;  // in the air at the scenario's start
  vo.detector = options.detector;
  vo.sim_detector_params = options.sim_detector_params;
  vo.autopilot = options.autopilot;
  vo.autopilot.static_baseline = options.static_baseline;
  const Eigen::Vector3d goal = options.goal.value_or(
      scenario.goal_m.value_or(scenario.start.position_m + Eigen::Vector3d(5, 0, 0)));
  vo.goal_m = goal;
  vehicle::SimVehicle uav(scenario, vo);
  const sim::World& world = uav.world();
  const autopilot::Autopilot& pilot = uav.pilot();

  const double straight = (goal - scenario.start.position_m).norm();
  const double time_limit = 3.0 * straight / scenario.vehicle.max_speed_mps + 10.0;

  double slow_since = -1.0, dist_sum = 0.0;
  Eigen::Vector3d last_p = world.uav().position_m;
  while (world.time() < time_limit) {
    uav.tick();
    const sim::QuadState& q = world.uav();
    const auto& events = uav.events();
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
        (pilot.mode() == autopilot::Mode::kArrived ? r.off_goal : r.freeze) = true;
        break;
      }
    } else {
      slow_since = -1.0;
    }
  }
  if (!r.reached && !r.collision && !r.off_goal && world.time() >= time_limit)
    (pilot.mode() == autopilot::Mode::kArrived ? r.off_goal : r.freeze) = true;
  r.goal_error_m = (world.uav().position_m - goal).norm();
  r.sim_s = world.time();
  r.mean_person_distance_m = r.frames ? dist_sum / r.frames : 0.0;
  if (scenario.people.empty()) r.min_person_clearance_m = r.mean_person_distance_m = 0.0;
  return r;
}

}  // namespace sf::bench
