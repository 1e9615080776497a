#include "skills/script.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <regex>
#include <set>

namespace sf::skills {

using nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kClimbMps = 0.5;  // takeoff and landing speed of the executor
constexpr double kYawRateRadps = 0.8;

struct Expander {
  const WorldInfo& world;
  const ScriptLimits& limits;
  std::vector<Problem>& problems;
  std::vector<Step>& steps;
  bool too_many = false;

  void block(const json& list, const std::string& path, int depth, int multiplier) {
    if (!list.is_array()) {
      problems.push_back({path, "must be a list of steps"});
      return;
    }
    if (list.empty()) problems.push_back({path, "must not be empty"});
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string sp = path + "/" + std::to_string(i);
      const json& s = list[i];
      if (s.is_object() && s.contains("repeat")) {
        repeat(s, sp, depth, multiplier);
        continue;
      }
      json args = validateCall(s, world, sp, problems);
      if (s.is_object() && s.contains("skill") && s["skill"].is_string() &&
          findSkill(s["skill"].get<std::string>()))
        add({s["skill"].get<std::string>(), args, sp}, multiplier);
    }
  }

  void repeat(const json& s, const std::string& path, int depth, int multiplier) {
    for (const auto& [k, v] : s.items())
      if (k != "repeat" && k != "steps")
        problems.push_back(
            {path + "/" + k, "unknown field in a repeat block (allowed: repeat, steps)"});
    if (depth + 1 > limits.max_depth) {
      problems.push_back(
          {path, "repeat blocks nest deeper than " + std::to_string(limits.max_depth)});
      return;
    }
    const json& n = s["repeat"];
    if (!n.is_number_integer() || n.get<long long>() < 1 ||
        n.get<long long>() > limits.max_repeat) {
      problems.push_back({path + "/repeat",
                          "must be a whole number from 1 to " + std::to_string(limits.max_repeat)});
      return;
    }
    if (!s.contains("steps")) {
      problems.push_back({path + "/steps", "is required"});
      return;
    }
    const int count = static_cast<int>(n.get<long long>());
    // Validate the body once; expand it `count` times.
    const std::size_t first = steps.size();
    block(s["steps"], path + "/steps", depth + 1, 1);
    const std::vector<Step> body(steps.begin() + static_cast<long>(first), steps.end());
    steps.resize(first);
    for (int r = 0; r < count * multiplier && !too_many; ++r)
      for (const Step& st : body) add(st, 1);
  }

  void add(const Step& st, int multiplier) {
    for (int r = 0; r < multiplier; ++r) {
      if (static_cast<int>(steps.size()) >= limits.max_steps) {
        if (!too_many)
          problems.push_back(
              {"/steps", "expands to more than " + std::to_string(limits.max_steps) + " steps"});
        too_many = true;
        return;
      }
      steps.push_back(st);
    }
  }
};

std::string fmtPoint(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f, %.1f)", p.x(), p.y(), p.z());
  return buf;
}

}  // namespace

std::vector<std::string> referencedNames(const std::string& text) {
  std::vector<std::string> out;
  static const std::regex ref(R"(\{([^{}]*)\})");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), ref); it != std::sregex_iterator();
       ++it) {
    std::string name = (*it)[1].str();
    out.push_back(name.substr(0, name.find('.')));
  }
  return out;
}

Eigen::Vector3d resolvePoint(const json& point, const WorldInfo& world,
                             const VehicleSnapshot& vehicle) {
  if (point.contains("landmark")) {
    if (const Landmark* l = world.findLandmark(point["landmark"].get<std::string>()))
      return l->position_m;
    return Eigen::Vector3d::Constant(std::nan(""));
  }
  const double z = point.contains("z_m") && point["z_m"].is_number() ? point["z_m"].get<double>()
                                                                     : vehicle.position_m.z();
  return {point["x_m"].get<double>(), point["y_m"].get<double>(),
          std::isnan(z) ? vehicle.position_m.z() : z};
}

Eigen::Vector3d moveTarget(const json& args, const VehicleSnapshot& vehicle) {
  const std::string dir = args["direction"].get<std::string>();
  const double d = args["distance_m"].get<double>();
  // "forward" is the heading given with the step, else the one it starts in.
  const double yaw = args.contains("heading_deg")
                         ? args["heading_deg"].get<double>() * std::numbers::pi / 180.0
                         : vehicle.yaw_rad;
  const Eigen::Vector3d fwd(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d left(-fwd.y(), fwd.x(), 0.0);
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  if (dir == "forward") delta = d * fwd;
  if (dir == "back") delta = -d * fwd;
  if (dir == "left") delta = d * left;
  if (dir == "right") delta = -d * left;
  if (dir == "up") delta = Eigen::Vector3d(0, 0, d);
  if (dir == "down") delta = Eigen::Vector3d(0, 0, -d);
  return vehicle.position_m + delta;
}

double expectedDuration(const Step& step, const WorldInfo& world, VehicleSnapshot& v) {
  const json& a = step.args;
  const double speed = a.contains("speed_mps") ? a["speed_mps"].get<double>() : world.max_speed_mps;
  auto flyTo = [&](const Eigen::Vector3d& p) {
    const double d = (p - v.position_m).norm();
    v.position_m = p;
    return 1.5 * d / std::max(0.1, speed) + 3.0;  // detours and acceleration
  };
  const std::string& s = step.skill;
  if (s == "takeoff") {
    const double alt = a["altitude_m"].get<double>();
    const double t = std::abs(alt - v.position_m.z()) / kClimbMps + 2.0;
    v.position_m.z() = alt;
    v.flying = true;
    return t;
  }
  if (s == "land") {
    const double t = v.position_m.z() / kClimbMps + 2.0;
    v.position_m.z() = 0.0;
    v.flying = false;
    return t;
  }
  if (s == "goto") return flyTo(resolvePoint(a, world, v));
  if (s == "move") return flyTo(moveTarget(a, v));
  if (s == "turn") {
    const double target = a.contains("yaw_deg") ? v.yaw_rad + a["yaw_deg"].get<double>() * kDeg
                                                : a["heading_deg"].get<double>() * kDeg;
    const double d = std::abs(std::remainder(target - v.yaw_rad, 2 * std::numbers::pi));
    v.yaw_rad = target;
    return (a.contains("yaw_deg") ? std::abs(a["yaw_deg"].get<double>()) * kDeg : d) /
               kYawRateRadps +
           1.0;
  }
  if (s == "hover") return a["duration_s"].get<double>();
  if (s == "scan") return a["sweep_deg"].get<double>() * kDeg / kYawRateRadps + 2.0;
  if (s == "return_home") {
    const double t = flyTo(Eigen::Vector3d(v.home_m.x(), v.home_m.y(), v.position_m.z()));
    return t + v.position_m.z() / kClimbMps + 2.0;
  }
  if (s == "fly_path") {
    double t = 0.0;
    const int loops = static_cast<int>(a["loop"].get<long long>());
    for (int l = 0; l < loops; ++l)
      for (const auto& w : a["waypoints"]) t += flyTo(resolvePoint(w, world, v));
    return t;
  }
  return 0.0;  // detect, count, report
}

ValidationResult validateScript(const json& script, const WorldInfo& world,
                                const VehicleSnapshot& vehicle, const ScriptLimits& limits) {
  ValidationResult r;
  if (!script.is_object()) {
    r.problems.push_back({"", "a script must be a JSON object {\"version\": 1, \"steps\": [...]}"});
    return r;
  }
  for (const auto& [k, v] : script.items())
    if (k != "version" && k != "steps" && k != "name" && k != "description")
      r.problems.push_back({"/" + k, "unknown field (allowed: version, steps, name, description)"});
  if (!script.contains("version"))
    r.problems.push_back({"/version", "is required (this server reads version 1)"});
  else if (!script["version"].is_number_integer() || script["version"].get<long long>() != 1)
    r.problems.push_back({"/version", "must be 1 (the only script version this server reads)"});
  for (const char* k : {"name", "description"})
    if (script.contains(k) && (!script[k].is_string() || script[k].get<std::string>().size() > 500))
      r.problems.push_back({std::string("/") + k, "must be a string of at most 500 characters"});
  if (!script.contains("steps")) {
    r.problems.push_back({"/steps", "is required"});
    return r;
  }
  Expander ex{world, limits, r.problems, r.steps};
  ex.block(script["steps"], "/steps", 0, 1);
  if (!r.problems.empty()) {
    r.steps.clear();
    return r;
  }

  // Dry run: vehicle state, targets, names, duration.
  VehicleSnapshot v = vehicle;
  std::set<std::string> names = {};
  std::set<std::string> reported_paths;
  auto once = [&](const std::string& path, const std::string& msg) {
    if (reported_paths.insert(path + msg).second) r.problems.push_back({path, msg});
  };
  for (const Step& st : r.steps) {
    const std::string& s = st.skill;
    const bool motion = s == "goto" || s == "move" || s == "turn" || s == "hover" || s == "scan" ||
                        s == "fly_path" || s == "land" || s == "return_home";
    if (s == "takeoff" && v.flying) once(st.path, "takeoff: the vehicle is already flying");
    if (motion && !v.flying) once(st.path, s + ": the vehicle is landed; take off first");
    if (s == "goto" && v.flying) {
      const Eigen::Vector3d p = resolvePoint(st.args, world, v);
      const std::string why = world.checkTarget(p);
      if (!why.empty()) once(st.path, "goto: " + why);
    }
    if (s == "move" && v.flying) {
      const Eigen::Vector3d p = moveTarget(st.args, v);
      const std::string why = world.checkTarget(p);
      if (!why.empty())
        once(st.path,
             "move " + st.args["direction"].get<std::string>() + " " + fmtPoint(p) + ": " + why);
    }
    if (s == "fly_path" && v.flying) {
      VehicleSnapshot w = v;
      for (std::size_t i = 0; i < st.args["waypoints"].size(); ++i) {
        const Eigen::Vector3d p = resolvePoint(st.args["waypoints"][i], world, w);
        w.position_m = p;
        const std::string why = world.checkTarget(p);
        if (!why.empty()) once(st.path + "/waypoints/" + std::to_string(i), "fly_path: " + why);
      }
    }
    if (s == "report") {
      static const std::regex ref(R"(\{([^{}]*)\})");
      static const std::regex good(R"(^[a-z_][a-z0-9_]*(\.(count|positions))?$)");
      const std::string text = st.args["text"].get<std::string>();
      for (auto it = std::sregex_iterator(text.begin(), text.end(), ref);
           it != std::sregex_iterator(); ++it)
        if (!std::regex_match((*it)[1].str(), good))
          once(st.path + "/text", "{" + (*it)[1].str() +
                                      "} is not a result reference ({name}, {name.count} or "
                                      "{name.positions})");
    }
    if (s == "report")
      for (const std::string& n : referencedNames(st.args["text"].get<std::string>()))
        if (!names.count(n))
          once(st.path + "/text", "refers to {" + n + "}, which no earlier detect or count stores" +
                                      " (add \"as\": \"" + n + "\" to one)");
    if ((s == "detect" || s == "count") && st.args.contains("as"))
      names.insert(st.args["as"].get<std::string>());
    if (v.flying || s == "takeoff") r.expected_duration_s += expectedDuration(st, world, v);
  }
  if (r.expected_duration_s > limits.max_duration_s) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the mission would take about %.0f s; the limit is %.0f s",
                  r.expected_duration_s, limits.max_duration_s);
    r.problems.push_back({"/steps", buf});
  }
  if (!r.problems.empty()) r.steps.clear();
  return r;
}

ValidationResult validateScriptText(std::string_view text, const WorldInfo& world,
                                    const VehicleSnapshot& vehicle, const ScriptLimits& limits) {
  if (text.size() > limits.max_bytes) {
    ValidationResult r;
    r.problems.push_back({"", "the script is " + std::to_string(text.size()) + " bytes; at most " +
                                  std::to_string(limits.max_bytes)});
    return r;
  }
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    ValidationResult r;
    r.problems.push_back({"", std::string("not valid JSON: ") + e.what()});
    return r;
  }
  return validateScript(j, world, vehicle, limits);
}

json ValidationResult::toJson() const {
  json ps = json::array();
  for (const auto& p : problems) ps.push_back({{"path", p.path}, {"message", p.message}});
  json st = json::array();
  for (const auto& s : steps) {
    json j = s.args;
    j["skill"] = s.skill;
    st.push_back({{"path", s.path}, {"call", j}});
  }
  return {
      {"ok", ok()}, {"problems", ps}, {"steps", st}, {"expected_duration_s", expected_duration_s}};
}

json scriptSchema(const WorldInfo* world, const ScriptLimits& limits) {
  json calls = json::array();
  for (const auto& skill : skillLibrary()) {
    json call = argumentSchema(skill, world);
    call["properties"]["skill"] = {{"const", skill.name}, {"description", skill.description}};
    json required = call.value("required", json::array());
    required.insert(required.begin(), "skill");
    call["required"] = required;
    calls.push_back(call);
  }
  calls.push_back(
      {{"type", "object"},
       {"description", "repeat the inner steps `repeat` times"},
       {"properties",
        {{"repeat", {{"type", "integer"}, {"minimum", 1}, {"maximum", limits.max_repeat}}},
         {"steps", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/step"}}}}}}},
       {"required", {"repeat", "steps"}},
       {"additionalProperties", false}});
  return {
      {"type", "object"},
      {"properties",
       {{"version", {{"const", 1}}},
        {"steps", {{"type", "array"}, {"minItems", 1}, {"items", {{"$ref", "#/$defs/step"}}}}}}},
      {"required", {"version", "steps"}},
      {"additionalProperties", false},
      {"$defs", {{"step", {{"oneOf", calls}}}}}};
}

}  // namespace sf::skills
