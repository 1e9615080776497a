#include "skills/skill_library.hpp"

#include <cmath>
#include <cstdio>
#include <regex>
#include <set>

namespace sf::skills {

WorldInfo worldInfo(const vehicle::Site& site) {
  WorldInfo w;
  w.geofence = site.geofence;
  w.max_speed_mps = site.max_speed_mps;
  w.landmarks = site.landmarks;
  return w;
}

using nlohmann::json;

std::string toString(const std::vector<Problem>& problems) {
  std::string out;
  for (const auto& p : problems) {
    out += (p.path.empty() ? std::string("/") : p.path) + ": " + p.message + "\n";
  }
  return out;
}

const Landmark* WorldInfo::findLandmark(std::string_view name) const {
  for (const auto& l : landmarks)
    if (l.name == name) return &l;
  return nullptr;
}

namespace {
std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
std::string fmt3(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", p.x(), p.y(), p.z());
  return buf;
}
}  // namespace

std::string WorldInfo::checkTarget(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d lo = geofence.min + Eigen::Vector3d::Constant(geofence_margin_m);
  const Eigen::Vector3d hi = geofence.max - Eigen::Vector3d::Constant(geofence_margin_m);
  if (!p.allFinite()) return "the target is not a finite point";
  if (p.x() < lo.x() || p.x() > hi.x() || p.y() < lo.y() || p.y() > hi.y())
    return fmt3(p) + " is outside the geofence (x " + fmt(lo.x()) + " to " + fmt(hi.x()) + ", y " +
           fmt(lo.y()) + " to " + fmt(hi.y()) + " m, " + fmt(geofence_margin_m) +
           " m inside its edge)";
  if (p.z() < min_altitude_m)
    return fmt3(p) + " is below the " + fmt(min_altitude_m) + " m minimum altitude";
  if (p.z() > maxAltitude())
    return fmt3(p) + " is above the " + fmt(maxAltitude()) + " m altitude limit";
  return {};
}

namespace {

FieldSpec number(std::string name, std::string description, double lo, double hi,
                 std::optional<double> fallback = std::nullopt, bool required = false) {
  FieldSpec f;
  f.name = std::move(name);
  f.type = FieldType::kNumber;
  f.description = std::move(description);
  f.min = lo;
  f.max = hi;
  f.fallback = fallback;
  f.required = required;
  return f;
}

FieldSpec text(std::string name, std::string description, std::vector<std::string> choices = {},
               bool required = false, std::optional<std::string> fallback = std::nullopt) {
  FieldSpec f;
  f.name = std::move(name);
  f.type = FieldType::kString;
  f.description = std::move(description);
  f.choices = std::move(choices);
  f.required = required;
  f.text_fallback = std::move(fallback);
  return f;
}

FieldSpec resultName() {
  FieldSpec f = text("as", "name to store the result under, for {name} in report text");
  f.identifier = true;
  f.max_length = 40;
  return f;
}

FieldSpec speed() {
  return number("speed_mps", "cruise speed, m/s (default: the vehicle's maximum)", 0.1, 5.0);
}

std::vector<SkillSpec> makeLibrary() {
  std::vector<SkillSpec> lib;
  lib.push_back({"takeoff",
                 "Arm and climb vertically to altitude_m. Only when landed.",
                 {number("altitude_m", "altitude above the floor, m", 0.5, 10.0, 1.2)}});
  lib.push_back({"land", "Descend at the current position and disarm.", {}});
  lib.push_back(
      {"goto",
       "Fly to a point (x_m, y_m and optionally z_m, world frame) or to a named landmark, "
       "avoiding walls and people.",
       {number("x_m", "target x, world frame, m", -1000, 1000),
        number("y_m", "target y, world frame, m", -1000, 1000),
        number("z_m", "target altitude, m (default: the current altitude)", 0, 100),
        text("landmark", "a named place of the world"), speed()}});
  lib.push_back(
      {"move",
       "Move relative to the vehicle, avoiding obstacles: forward is heading_deg when given "
       "(the heading the user meant, e.g. the one the vehicle had when asked), else the "
       "vehicle's heading at take-off turned by the turn steps since (not where it turned to "
       "look at someone); the distance is from where the steps before left it.",
       {text("direction", "which way", {"forward", "back", "left", "right", "up", "down"}, true),
        number("distance_m", "how far, m", 0.1, 50.0, std::nullopt, true),
        number("heading_deg", "the heading forward is taken in, degrees (0 = +x, 90 = +y)", -360,
               360),
        speed()}});
  lib.push_back({"turn",
                 "Rotate in place: yaw_deg relative (positive is to the left, "
                 "counter-clockwise) or heading_deg absolute (0 = +x, 90 = +y).",
                 {number("yaw_deg", "relative rotation, degrees, positive to the left", -360, 360),
                  number("heading_deg", "absolute heading, degrees", -360, 360)}});
  lib.push_back({"hover",
                 "Hold the current position.",
                 {number("duration_s", "how long, s", 0.0, 300.0, 5.0)}});
  lib.push_back({"scan",
                 "Rotate in place while perceiving; what is seen is remembered for detect "
                 "and count.",
                 {number("sweep_deg", "how far to rotate, degrees", 10.0, 360.0, 360.0)}});
  lib.push_back({"detect",
                 "List the objects of a class seen in the last scan, or visible now when no "
                 "scan was made, with their positions; only those within radius_m of a landmark "
                 "when near is given.",
                 {text("class", "object class", {"person"}, false, "person"), resultName(),
                  text("near", "a named place of the world"),
                  number("radius_m", "how near to it, m", 0.5, 20.0, 3.0)}});
  lib.push_back({"count",
                 "Count the objects of a class seen in the last scan, or visible now; only those "
                 "within radius_m of a landmark when near is given.",
                 {text("class", "object class", {"person"}, false, "person"), resultName(),
                  text("near", "a named place of the world"),
                  number("radius_m", "how near to it, m", 0.5, 20.0, 3.0)}});
  {
    FieldSpec t = text("text", "what to tell the user; {name} inserts a stored result", {}, true);
    t.max_length = 500;
    lib.push_back({"report", "Tell the user something.", {t}});
  }
  lib.push_back({"return_home", "Fly back to the take-off point and land.", {}});
  {
    FieldSpec w;
    w.name = "waypoints";
    w.type = FieldType::kWaypoints;
    w.description = "points to visit in order: {x_m, y_m[, z_m]} or {landmark}";
    w.required = true;
    FieldSpec loop = number("loop", "how many times to fly the path", 1, 20, 1);
    loop.type = FieldType::kInteger;
    lib.push_back(
        {"fly_path", "Follow waypoints in order (rectangles, patrols).", {w, loop, speed()}});
  }
  return lib;
}

json typeSchema(const FieldSpec& f, const WorldInfo* world) {
  json s;
  switch (f.type) {
    case FieldType::kNumber:
    case FieldType::kInteger:
      s["type"] = f.type == FieldType::kNumber ? "number" : "integer";
      if (f.min) s["minimum"] = *f.min;
      if (f.max) s["maximum"] = *f.max;
      if (f.fallback) s["default"] = *f.fallback;
      break;
    case FieldType::kString: {
      s["type"] = "string";
      std::vector<std::string> choices = f.choices;
      if ((f.name == "landmark" || f.name == "near") && world)
        for (const auto& l : world->landmarks) choices.push_back(l.name);
      if (!choices.empty()) s["enum"] = choices;
      if (f.identifier) s["pattern"] = "^[a-z_][a-z0-9_]*$";
      s["maxLength"] = f.max_length;
      if (f.text_fallback) s["default"] = *f.text_fallback;
      break;
    }
    case FieldType::kWaypoints: {
      json point = {{"type", "object"},
                    {"additionalProperties", false},
                    {"properties",
                     {{"x_m", {{"type", "number"}}},
                      {"y_m", {{"type", "number"}}},
                      {"z_m", {{"type", "number"}}},
                      {"landmark", {{"type", "string"}}}}}};
      if (world) {
        std::vector<std::string> names;
        for (const auto& l : world->landmarks) names.push_back(l.name);
        point["properties"]["landmark"]["enum"] = names;
      }
      s = {{"type", "array"}, {"minItems", 1}, {"maxItems", 50}, {"items", point}};
      break;
    }
  }
  s["description"] = f.description;
  return s;
}

bool isNumber(const json& v) {
  return v.is_number() && std::isfinite(v.get<double>());
}

/// A waypoint object → its point, or problems. `z_default` for points without z.
std::optional<Eigen::Vector3d> waypointOf(const json& w, const WorldInfo& world,
                                          const std::string& path, std::vector<Problem>& problems) {
  if (!w.is_object()) {
    problems.push_back({path, "must be an object {x_m, y_m[, z_m]} or {landmark}"});
    return std::nullopt;
  }
  for (const auto& [k, v] : w.items())
    if (k != "x_m" && k != "y_m" && k != "z_m" && k != "landmark")
      problems.push_back({path + "/" + k, "unknown field (allowed: x_m, y_m, z_m, landmark)"});
  if (w.contains("landmark")) {
    if (w.contains("x_m") || w.contains("y_m") || w.contains("z_m")) {
      problems.push_back({path, "give either a landmark or coordinates, not both"});
      return std::nullopt;
    }
    if (!w["landmark"].is_string()) {
      problems.push_back({path + "/landmark", "must be a string"});
      return std::nullopt;
    }
    const Landmark* l = world.findLandmark(w["landmark"].get<std::string>());
    if (!l) {
      std::string names;
      for (const auto& x : world.landmarks) names += (names.empty() ? "" : ", ") + x.name;
      problems.push_back({path + "/landmark", "unknown landmark '" +
                                                  w["landmark"].get<std::string>() +
                                                  "' (this world has: " + names + ")"});
      return std::nullopt;
    }
    return l->position_m;
  }
  bool ok = true;
  for (const char* k : {"x_m", "y_m"})
    if (!w.contains(k)) {
      problems.push_back({path + "/" + k, "is required"});
      ok = false;
    }
  for (const char* k : {"x_m", "y_m", "z_m"})
    if (w.contains(k) && !isNumber(w[k])) {
      problems.push_back({path + "/" + k, "must be a number"});
      ok = false;
    }
  if (!ok) return std::nullopt;
  return Eigen::Vector3d(w["x_m"].get<double>(), w["y_m"].get<double>(),
                         w.contains("z_m") ? w["z_m"].get<double>() : std::nan(""));
}

}  // namespace

const std::vector<SkillSpec>& skillLibrary() {
  static const std::vector<SkillSpec> lib = makeLibrary();
  return lib;
}

const SkillSpec* findSkill(std::string_view name) {
  for (const auto& s : skillLibrary())
    if (s.name == name) return &s;
  return nullptr;
}

json argumentSchema(const SkillSpec& skill, const WorldInfo* world) {
  json props = json::object();
  json required = json::array();
  for (const auto& f : skill.fields) {
    json fs = typeSchema(f, world);
    if (skill.name == "takeoff" && f.name == "altitude_m" && world)
      fs["maximum"] = world->maxAltitude();
    if (f.name == "speed_mps" && world) fs["maximum"] = world->max_speed_mps;
    props[f.name] = fs;
    if (f.required) required.push_back(f.name);
  }
  json s = {{"type", "object"}, {"properties", props}, {"additionalProperties", false}};
  if (!required.empty()) s["required"] = required;
  if (skill.name == "goto")
    s["oneOf"] = json::array({{{"required", {"landmark"}}}, {{"required", {"x_m", "y_m"}}}});
  if (skill.name == "turn")
    s["oneOf"] = json::array({{{"required", {"yaw_deg"}}}, {{"required", {"heading_deg"}}}});
  return s;
}

json libraryJson(const WorldInfo* world) {
  json out = json::array();
  for (const auto& s : skillLibrary())
    out.push_back({{"name", s.name},
                   {"description", s.description},
                   {"parameters", argumentSchema(s, world)}});
  return out;
}

json validateCall(const json& step, const WorldInfo& world, const std::string& path,
                  std::vector<Problem>& problems) {
  json args = json::object();
  if (!step.is_object()) {
    problems.push_back({path, "a step must be an object with a \"skill\" (or a \"repeat\" block)"});
    return args;
  }
  if (!step.contains("skill")) {
    problems.push_back({path + "/skill", "is required"});
    return args;
  }
  if (!step["skill"].is_string()) {
    problems.push_back({path + "/skill", "must be a string naming a skill"});
    return args;
  }
  const std::string name = step["skill"].get<std::string>();
  const SkillSpec* skill = findSkill(name);
  if (!skill) {
    std::string names;
    for (const auto& s : skillLibrary()) names += (names.empty() ? "" : ", ") + s.name;
    problems.push_back(
        {path + "/skill", "unknown skill '" + name + "' (the skills are: " + names + ")"});
    return args;
  }
  const std::size_t before = problems.size();
  for (const auto& [k, v] : step.items()) {
    if (k == "skill") continue;
    bool known = false;
    for (const auto& f : skill->fields) known |= f.name == k;
    if (!known) {
      std::string allowed;
      for (const auto& f : skill->fields) allowed += (allowed.empty() ? "" : ", ") + f.name;
      problems.push_back({path + "/" + k, "unknown field for " + name +
                                              (allowed.empty() ? " (it takes no arguments)"
                                                               : " (allowed: " + allowed + ")")});
    }
  }
  for (const auto& f : skill->fields) {
    const std::string fp = path + "/" + f.name;
    if (!step.contains(f.name)) {
      if (f.required)
        problems.push_back({fp, "is required"});
      else if (f.fallback)
        args[f.name] = *f.fallback;
      else if (f.text_fallback)
        args[f.name] = *f.text_fallback;
      continue;
    }
    const json& v = step[f.name];
    switch (f.type) {
      case FieldType::kNumber:
      case FieldType::kInteger: {
        if (!isNumber(v)) {
          problems.push_back(
              {fp, "must be a number" + std::string(v.is_string() ? " (got a string)" : "")});
          break;
        }
        const double x = v.get<double>();
        if (f.type == FieldType::kInteger && std::floor(x) != x) {
          problems.push_back({fp, fmt(x) + " must be a whole number"});
          break;
        }
        double hi = f.max.value_or(1e300);
        std::string hi_what = fmt(hi);
        if (name == "takeoff" && f.name == "altitude_m") {
          hi = std::min(hi, world.maxAltitude());
          hi_what = fmt(hi) + " m altitude limit";
        }
        if (f.name == "speed_mps") {
          hi = std::min(hi, world.max_speed_mps);
          hi_what = fmt(hi) + " m/s the vehicle can fly";
        }
        if (f.min && x < *f.min)
          problems.push_back({fp, fmt(x) + " is below the minimum of " + fmt(*f.min)});
        else if (x > hi)
          problems.push_back(
              {fp, fmt(x) + " is above the " + hi_what + (hi_what == fmt(hi) ? " maximum" : "")});
        else
          args[f.name] = f.type == FieldType::kInteger ? json(static_cast<long long>(x)) : json(x);
        break;
      }
      case FieldType::kString: {
        if (!v.is_string()) {
          problems.push_back({fp, "must be a string"});
          break;
        }
        const std::string s = v.get<std::string>();
        if (s.size() > f.max_length) {
          problems.push_back(
              {fp, "is longer than " + std::to_string(f.max_length) + " characters"});
          break;
        }
        if (!f.choices.empty() &&
            std::find(f.choices.begin(), f.choices.end(), s) == f.choices.end()) {
          std::string allowed;
          for (const auto& c : f.choices) allowed += (allowed.empty() ? "" : ", ") + c;
          problems.push_back({fp, "'" + s + "' is not one of: " + allowed});
          break;
        }
        if (f.identifier && !std::regex_match(s, std::regex("[a-z_][a-z0-9_]*"))) {
          problems.push_back({fp, "'" + s + "' must be a lower-case name (letters, digits, _)"});
          break;
        }
        if ((f.name == "landmark" || f.name == "near") && !world.findLandmark(s)) {
          std::string names;
          for (const auto& x : world.landmarks) names += (names.empty() ? "" : ", ") + x.name;
          problems.push_back({fp, "unknown landmark '" + s + "' (this world has: " + names + ")"});
          break;
        }
        args[f.name] = s;
        break;
      }
      case FieldType::kWaypoints: {
        if (!v.is_array() || v.empty()) {
          problems.push_back({fp, "must be a non-empty list of waypoints"});
          break;
        }
        if (v.size() > 50) {
          problems.push_back({fp, "has " + std::to_string(v.size()) + " waypoints; at most 50"});
          break;
        }
        json pts = json::array();
        for (std::size_t i = 0; i < v.size(); ++i) {
          const std::string wp = fp + "/" + std::to_string(i);
          if (auto p = waypointOf(v[i], world, wp, problems)) {
            json j = v[i];
            pts.push_back(j);
          }
        }
        args[f.name] = pts;
        break;
      }
    }
  }
  // The skill's own rules.
  if (name == "goto") {
    const bool lm = step.contains("landmark");
    const bool xy = step.contains("x_m") || step.contains("y_m") || step.contains("z_m");
    if (lm && xy)
      problems.push_back({path, "goto takes either a landmark or coordinates, not both"});
    else if (!lm && !(step.contains("x_m") && step.contains("y_m")))
      problems.push_back({path, "goto needs a landmark, or x_m and y_m (and optionally z_m)"});
  }
  if (name == "turn") {
    const int n = step.contains("yaw_deg") + step.contains("heading_deg");
    if (n != 1) problems.push_back({path, "turn takes exactly one of yaw_deg or heading_deg"});
  }
  if (problems.size() > before) return json::object();
  return args;
}

}  // namespace sf::skills
