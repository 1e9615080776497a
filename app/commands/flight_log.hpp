#pragma once
// The per-frame flight log that `fly --record` and `run --record` write and
// the page replays (docs/web.md, "Replay"): JSON lines, a header and then one
// line per camera frame with the truth (UAV, people), what the autopilot
// believed (tracks, predictions, the map) and what it planned.

#include "planner_core/autopilot/autopilot.hpp"
#include "sim/world.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace sf::app {

/// A one-line description of an autopilot event, for the terminal and the log.
std::string describe(const autopilot::Event& e);

/// The log's first line: the scene's walls and pillars, the camera, the run.
nlohmann::json flightLogHeader(const sim::Scenario& scenario, std::uint64_t seed,
                               const std::string& planner, const std::string& detector,
                               const std::optional<Eigen::Vector3d>& goal_m);

/// One frame's line. `frame` counts the frames written; the static map and the
/// possible unseen people go in every 15th.
nlohmann::json flightLogFrame(const sim::World& world, const autopilot::Autopilot& pilot,
                              const std::vector<autopilot::Event>& events, long frame);

}  // namespace sf::app
