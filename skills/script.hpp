#pragma once
// Skill scripts (docs/skills.md): versioned JSON with steps and bounded repeat
// blocks. Validation reports every problem with its path and dry-runs the
// script from the vehicle's state, so that vehicle-state rules ("take off only
// when landed"), the geofence for relative moves and the expected duration are
// checked before anything moves.

#include "skills/skill_library.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace sf::skills {

struct ScriptLimits {
  int max_steps = 200;                ///< after expanding repeat blocks
  int max_repeat = 20;                ///< count of one repeat block
  int max_depth = 3;                  ///< nesting of repeat blocks
  double max_duration_s = 900.0;      ///< the dry run's expected duration
  std::size_t max_bytes = 64 * 1024;  ///< script text, for validateScriptText
};

/// Where the vehicle is when the script would start.
struct VehicleSnapshot {
  bool flying = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  Eigen::Vector3d home_m = Eigen::Vector3d::Zero();  ///< take-off point (x, y), floor z
  double battery_pct = -1.0;                         ///< state of charge, -1 when unknown
};

/// One skill call after expansion.
struct Step {
  std::string skill;
  nlohmann::json args;  ///< validated, with defaults filled in
  std::string path;     ///< where in the script, e.g. /steps/5/steps/0
};

struct ValidationResult {
  std::vector<Problem> problems;
  std::vector<Step> steps;           ///< expanded; empty when there are problems
  double expected_duration_s = 0.0;  ///< the dry run's estimate
  bool ok() const { return problems.empty(); }
  nlohmann::json toJson() const;
};

ValidationResult validateScript(const nlohmann::json& script, const WorldInfo& world,
                                const VehicleSnapshot& vehicle, const ScriptLimits& limits = {});
/// As validateScript, from text: malformed JSON or oversized text is a problem too.
ValidationResult validateScriptText(std::string_view text, const WorldInfo& world,
                                    const VehicleSnapshot& vehicle,
                                    const ScriptLimits& limits = {});

/// A whole script as a JSON Schema: {version: 1, steps: [skill call | repeat
/// block]}, each skill call's arguments as in argumentSchema(). What an LLM
/// sees as the parameters of its one tool; validateScript() stays the judge.
nlohmann::json scriptSchema(const WorldInfo* world = nullptr, const ScriptLimits& limits = {});

/// The names `{name}` / `{name.field}` that a report text refers to.
std::vector<std::string> referencedNames(const std::string& text);

/// Rough time a skill takes (the dry run's model), from `from` with the result
/// position in `to`; used for the duration limit and step timeouts.
double expectedDuration(const Step& step, const WorldInfo& world, VehicleSnapshot& vehicle);

/// A motion skill's target from a vehicle state (goto, move; fly_path waypoint
/// i), NaN z replaced by the current altitude.
Eigen::Vector3d resolvePoint(const nlohmann::json& point, const WorldInfo& world,
                             const VehicleSnapshot& vehicle);
Eigen::Vector3d moveTarget(const nlohmann::json& args, const VehicleSnapshot& vehicle);

}  // namespace sf::skills
