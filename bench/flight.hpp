#pragma once
// One simulated flight: the world, SimDetector (or UDepthDetector), the
// autopilot flying to a goal, and the benchmarks' outcome definitions
// (docs/benchmarks.md: collision, freezing, success).

#include "planner_core/autopilot/autopilot.hpp"
#include "sim/world.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <functional>
#include <optional>
#include <vector>

namespace sf::bench {

struct FlightOptions {
  std::uint64_t seed = 1;
  bool static_baseline = false;
  vehicle::SimDetectorKind detector = vehicle::SimDetectorKind::kSim;
  std::optional<perception::SimDetectorParams> sim_detector_params;  ///< overrides the kind's
  std::optional<Eigen::Vector3d> goal;   ///< default: the scenario's goal
  autopilot::AutopilotParams autopilot;  ///< static_baseline above overrides its flag
};

struct FlightResult {
  bool collision = false, freeze = false, reached = false;
  /// The autopilot said it arrived (by its own estimate) and held there, but
  /// the truth stayed more than 0.3 m from the goal: the odometry's drift, not
  /// a freeze. Not a success either.
  bool off_goal = false;
  double goal_error_m = 0.0;  ///< true distance to the goal at the end
  bool success() const { return reached && !collision && !freeze; }
  double min_person_clearance_m = 1e9;  ///< surface to surface, over the flight
  double mean_person_distance_m =
      0.0;  ///< centre of the UAV to the nearest pedestrian's body, averaged
  double min_static_clearance_m = 1e9;
  double time_to_goal_s = 0.0;
  double path_length_m = 0.0;
  double sim_s = 0.0;
  std::vector<double> perception_ms, planning_ms;
  std::vector<autopilot::Event> events;
  int frames = 0;
};

/// Called after every frame with the world, the autopilot and the frame's events.
using FrameObserver = std::function<void(const sim::World&, const autopilot::Autopilot&,
                                         const std::vector<autopilot::Event>&)>;

FlightResult fly(const sim::Scenario& scenario, const FlightOptions& options,
                 const FrameObserver& observer = {});

/// Applies a seed's variation (benchmarks.md §3): pedestrians' start phase and the
/// UAV's start position by up to 0.3 m, less where that would leave under 0.1 m
/// between the vehicle's body and a wall (the offset shortened in tenths).
sim::Scenario varied(const sim::Scenario& s, std::uint64_t seed);

}  // namespace sf::bench
