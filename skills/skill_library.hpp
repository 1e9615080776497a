#pragma once
// The vetted skill library: every skill an LLM (or the builtin interpreter) may
// call, with its arguments described once, from which both the JSON Schema an
// LLM sees and the strict validation of a call are derived.

#include "planner_core/geometry/box.hpp"
#include "vehicle/vehicle.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sf::skills {

/// One thing wrong with a script or a call: where (a JSON pointer such as
/// `/steps/3/altitude_m`) and what.
struct Problem {
  std::string path;
  std::string message;
};
/// "path: message" lines.
std::string toString(const std::vector<Problem>& problems);

using Landmark = vehicle::Landmark;

/// What validation and execution need to know of the world.
struct WorldInfo {
  geometry::Aabb geofence;
  double geofence_margin_m = 0.3;  ///< targets must lie this far inside the geofence
  double min_altitude_m = 0.5;     ///< flying targets no lower than this
  double max_speed_mps = 1.5;
  std::vector<Landmark> landmarks;

  const Landmark* findLandmark(std::string_view name) const;
  /// Highest allowed altitude: the geofence's top less the margin.
  double maxAltitude() const { return geofence.max.z() - geofence_margin_m; }
  /// Empty when p is an allowed flying target, else why not.
  std::string checkTarget(const Eigen::Vector3d& p) const;
};

/// The validation view of a vehicle's site: its geofence, speed limit and
/// landmarks, with the default margins.
WorldInfo worldInfo(const vehicle::Site& site);

enum class FieldType { kNumber, kInteger, kString, kWaypoints };

struct FieldSpec {
  std::string name;
  FieldType type = FieldType::kNumber;
  std::string description;
  bool required = false;
  std::optional<double> min, max;            ///< numbers
  std::optional<double> fallback;            ///< default for numbers
  std::optional<std::string> text_fallback;  ///< default for strings
  std::vector<std::string> choices;          ///< strings: allowed values (empty: any, or a name)
  bool identifier = false;                   ///< strings: [a-z_][a-z0-9_]* (result names)
  std::size_t max_length = 500;              ///< strings
};

struct SkillSpec {
  std::string name;
  std::string description;
  std::vector<FieldSpec> fields;
};

/// Every skill, in the order of agent.md.
const std::vector<SkillSpec>& skillLibrary();
const SkillSpec* findSkill(std::string_view name);
/// A skill's arguments as a JSON Schema (draft 2020-12) object; `world` fills
/// in the ranges that depend on it (altitude, landmarks).
nlohmann::json argumentSchema(const SkillSpec& skill, const WorldInfo* world = nullptr);
/// The whole library: [{name, description, parameters}] for REST and LLM tools.
nlohmann::json libraryJson(const WorldInfo* world = nullptr);

/// Checks one step object ({"skill": ..., fields}) on its own: the skill exists,
/// no unknown fields, types, ranges, required fields and the skill's own rules
/// (exactly one way to give a goto target, ...). Returns the arguments with
/// defaults filled in (without "skill"), and appends problems under `path`.
nlohmann::json validateCall(const nlohmann::json& step, const WorldInfo& world,
                            const std::string& path, std::vector<Problem>& problems);

}  // namespace sf::skills
