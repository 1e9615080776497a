#pragma once
// Natural-language feedback: what the executor and the autopilot do, said the
// way a pilot would say it over the radio. Each message goes out with a
// machine-readable event (skills/executor.hpp).

#include "planner_core/autopilot/autopilot.hpp"
#include "skills/scene_memory.hpp"
#include "skills/script.hpp"

#include <string>
#include <vector>

namespace sf::skills {

/// "end_of_corridor" → "the end of corridor".
std::string placeName(const std::string& landmark);
/// "(3.0, 1.0, 1.2)".
std::string pointText(const Eigen::Vector3d& p);
/// A number with `decimals` digits after the point, as said to the user: "1.5".
std::string fixed(double v, int decimals = 1);
/// "1 person", "2 people", "no people".
std::string countText(std::size_t n, const std::string& cls);

/// What a step is about to do ("Taking off to 1.5 m.").
std::string stepStartText(const Step& step, const WorldInfo& world);
/// What a step achieved ("Arrived at the end of corridor.").
std::string stepDoneText(const Step& step, const WorldInfo& world,
                         const autopilot::VehicleState& state);

/// An autopilot event, relative to the vehicle ("I see a person 4 m ahead,
/// walking toward me at 1.0 m/s."). Empty for events not worth saying.
std::string autopilotEventText(const autopilot::Event& e, const autopilot::VehicleState& state,
                               const std::vector<perception::Track>& tracks);

/// Where an object is relative to the vehicle: "4.2 m ahead on my left".
std::string relativePlace(const Eigen::Vector2d& object, const autopilot::VehicleState& state);
/// "walking toward me at 1.0 m/s", "standing still", ...
std::string motionText(const Eigen::Vector2d& object, const Eigen::Vector2d& velocity,
                       const autopilot::VehicleState& state);

/// A report's text with {name}, {name.count}, {name.count_min}, {name.count_max}
/// and {name.positions} filled in from `results` (each {"count": n, "count_min",
/// "count_max", "objects": [{"x_m", "y_m"}, ...]}); {name} is the count with its
/// doubt, "2 (perhaps 1)" or "3 (perhaps 6)".
std::string fillReport(const std::string& text, const nlohmann::json& results);

}  // namespace sf::skills
