#include "sim/scenario.hpp"

#include "planner_core/geometry/pose.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace sf::sim {

using nlohmann::json;

const char* to_string(ObjectClass c) {
  switch (c) {
    case ObjectClass::kNone:
      return "none";
    case ObjectClass::kFloor:
      return "floor";
    case ObjectClass::kWall:
      return "wall";
    case ObjectClass::kPillar:
      return "pillar";
    case ObjectClass::kBox:
      return "box";
    case ObjectClass::kPerson:
      return "person";
  }
  return "unknown";
}

std::optional<ObjectClass> objectClassFromString(std::string_view text) {
  for (auto c : {ObjectClass::kNone, ObjectClass::kFloor, ObjectClass::kWall, ObjectClass::kPillar,
                 ObjectClass::kBox, ObjectClass::kPerson}) {
    if (text == to_string(c)) return c;
  }
  return std::nullopt;
}

const Landmark* Scenario::findLandmark(std::string_view landmark) const {
  for (const auto& l : landmarks)
    if (l.name == landmark) return &l;
  return nullptr;
}

ScenarioError::ScenarioError(std::string file, std::string field, std::string problem)
    : std::runtime_error(file + ": " + (field.empty() ? std::string("/") : field) + ": " + problem),
      file_(std::move(file)),
      field_(std::move(field)),
      problem_(std::move(problem)) {}

namespace {

std::string typeName(const json& j) {
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "null";
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Reads one JSON object strictly: each field is read at most once with its
// type and range checked, and finish() rejects fields nobody asked for (typos).
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string path, const std::string& file)
      : j_(j), path_(std::move(path)), file_(file) {
    if (!j_.is_object()) fail(path_, "expected an object, got " + typeName(j_));
  }

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw ScenarioError(file_, field, problem);
  }
  std::string at(const std::string& key) const { return path_ + "/" + key; }

  bool has(const std::string& key) const { return j_.contains(key); }

  const json* get(const std::string& key) {
    seen_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  const json& require(const std::string& key) {
    const json* v = get(key);
    if (!v) fail(at(key), "required field is missing");
    return *v;
  }

  double number(const std::string& key, std::optional<double> fallback, double lo, double hi) {
    const json* v = get(key);
    if (!v) {
      if (!fallback) fail(at(key), "required field is missing");
      return *fallback;
    }
    return checkNumber(*v, at(key), lo, hi);
  }
  /// Overrides `inout` (a default) when the field is present.
  void update(const std::string& key, double& inout, double lo, double hi) {
    inout = number(key, std::optional<double>(inout), lo, hi);
  }
  int integer(const std::string& key, int fallback, int lo, int hi) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_number_integer()) fail(at(key), "expected an integer, got " + typeName(*v));
    const auto x = v->get<long long>();
    if (x < lo || x > hi)
      fail(at(key), std::to_string(x) + " is outside [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    return static_cast<int>(x);
  }
  bool boolean(const std::string& key, bool fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_boolean()) fail(at(key), "expected true or false, got " + typeName(*v));
    return v->get<bool>();
  }
  std::string string(const std::string& key, std::optional<std::string> fallback) {
    const json* v = get(key);
    if (!v) {
      if (!fallback) fail(at(key), "required field is missing");
      return *fallback;
    }
    if (!v->is_string()) fail(at(key), "expected a string, got " + typeName(*v));
    return v->get<std::string>();
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vec(const std::string& key) {
    return vecOf<N>(require(key), at(key));
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vecOf(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() != N)
      fail(path, "expected an array of " + std::to_string(N) + " numbers, got " +
                     (v.is_array() ? "an array of " + std::to_string(v.size()) : typeName(v)));
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i)
      out[i] = checkNumber(v[i], path + "/" + std::to_string(i), -1e6, 1e6);
    return out;
  }
  const json& array(const std::string& key, bool required) {
    static const json empty = json::array();
    const json* v = get(key);
    if (!v) {
      if (required) fail(at(key), "required field is missing");
      return empty;
    }
    if (!v->is_array()) fail(at(key), "expected an array, got " + typeName(*v));
    return *v;
  }
  ObjectReader object(const std::string& key) { return ObjectReader(require(key), at(key), file_); }

  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!seen_.count(it.key())) fail(at(it.key()), "unknown field");
  }

  double checkNumber(const json& v, const std::string& path, double lo, double hi) const {
    if (!v.is_number()) fail(path, "expected a number, got " + typeName(v));
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(path, "expected a finite number");
    if (x < lo || x > hi) fail(path, fmt(x) + " is outside [" + fmt(lo) + ", " + fmt(hi) + "]");
    return x;
  }

 private:
  const json& j_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> seen_;
};

geometry::Aabb readBox(ObjectReader& r) {
  geometry::Aabb b{r.vec<3>("min"), r.vec<3>("max")};
  for (int i = 0; i < 3; ++i)
    if (!(b.min[i] < b.max[i])) r.fail(r.at("max"), "max must be greater than min on every axis");
  return b;
}

void readVehicle(ObjectReader r, VehicleParams& v) {
  r.update("radius_m", v.radius_m, 0.01, 5.0);
  r.update("max_speed_mps", v.max_speed_mps, 0.01, 50.0);
  r.update("max_accel_mps2", v.max_accel_mps2, 0.01, 100.0);
  r.update("max_yaw_rate_radps", v.max_yaw_rate_radps, 0.01, 20.0);
  r.finish();
}

void readCamera(ObjectReader r, CameraParams& c) {
  c.width_px = r.integer("width_px", c.width_px, 16, 4096);
  c.height_px = r.integer("height_px", c.height_px, 16, 4096);
  r.update("hfov_deg", c.hfov_deg, 10.0, 170.0);
  r.update("vfov_deg", c.vfov_deg, 10.0, 170.0);
  r.update("rate_hz", c.rate_hz, 1.0, 1000.0);
  r.update("min_range_m", c.min_range_m, 0.01, 100.0);
  r.update("max_range_m", c.max_range_m, 0.1, 65.0);
  if (c.max_range_m <= c.min_range_m)
    r.fail(r.at("max_range_m"), "must be greater than min_range_m");
  r.finish();
}

void readDepthNoise(ObjectReader r, DepthNoiseParams& n) {
  n.enabled = r.boolean("enabled", n.enabled);
  r.update("sigma_coeff_per_m", n.sigma_coeff_per_m, 0.0, 1.0);
  r.update("invalid_fraction", n.invalid_fraction, 0.0, 0.99);
  r.update("quantization_m", n.quantization_m, 0.001, 0.001);
  r.finish();
}

void readDetectorNoise(ObjectReader r, DetectorNoiseParams& n) {
  r.update("edge_jitter_px", n.edge_jitter_px, 0.0, 100.0);
  r.update("miss_rate", n.miss_rate, 0.0, 1.0);
  r.update("false_positives_per_frame", n.false_positives_per_frame, 0.0, 10.0);
  n.latency_frames = r.integer("latency_frames", n.latency_frames, 0, 30);
  r.finish();
}

void readPoseNoise(ObjectReader r, PoseNoiseParams& n) {
  r.update("position_sigma_m", n.position_sigma_m, 0.0, 1.0);
  r.update("velocity_sigma_mps", n.velocity_sigma_mps, 0.0, 1.0);
  r.update("yaw_sigma_rad", n.yaw_sigma_rad, 0.0, 0.5);
  r.update("drift_m_per_sqrt_s", n.drift_m_per_sqrt_s, 0.0, 1.0);
  r.update("drift_m_per_sqrt_m", n.drift_m_per_sqrt_m, 0.0, 1.0);
  r.update("yaw_drift_rad_per_sqrt_s", n.yaw_drift_rad_per_sqrt_s, 0.0, 0.5);
  r.update("dead_reckoning_mps_per_sqrt_s", n.dead_reckoning_mps_per_sqrt_s, 0.0, 5.0);
  r.update("recovery_s", n.recovery_s, 0.01, 60.0);
  r.finish();
}

void readBody(ObjectReader r, BodyParams& b) {
  r.update("width_m", b.width_m, 0.05, 5.0);
  r.update("depth_m", b.depth_m, 0.05, 5.0);
  r.update("height_m", b.height_m, 0.1, 5.0);
  r.finish();
}

void readBodyRanges(ObjectReader r, BodyRanges& b) {
  auto range = [&](const char* key, double& lo, double& hi, double min, double max) {
    if (!r.has(key)) return;
    const auto v = r.vec<2>(key);
    if (!(v[0] >= min && v[1] <= max && v[0] <= v[1]))
      r.fail(r.at(key), "expected [low, high] with " + fmt(min) + " <= low <= high <= " + fmt(max));
    lo = v[0];
    hi = v[1];
  };
  range("width_m", b.width_min_m, b.width_max_m, 0.05, 5.0);
  range("depth_m", b.depth_min_m, b.depth_max_m, 0.05, 5.0);
  range("height_m", b.height_min_m, b.height_max_m, 0.1, 5.0);
  r.finish();
}

PersonSpec readPerson(ObjectReader r) {
  PersonSpec p;
  p.name = r.string("name", std::nullopt);
  p.speed_mps = r.number("speed_mps", std::nullopt, 0.0, 20.0);
  p.phase = r.number("phase", 0.0, 0.0, 1.0);
  if (p.phase >= 1.0) p.phase = 0.0;
  p.pause_s = r.number("pause_s", 0.0, 0.0, 600.0);
  p.group = r.string("group", std::string());
  if (r.has("body")) {
    BodyParams b;
    readBody(r.object("body"), b);
    p.body = b;
  }
  const std::string mode = r.string("path", std::string("back_and_forth"));
  if (mode == "back_and_forth") {
    p.mode = PathMode::kBackAndForth;
  } else if (mode == "loop") {
    p.mode = PathMode::kLoop;
  } else {
    r.fail(r.at("path"), "\"" + mode + "\" is not a path mode (back_and_forth, loop)");
  }
  const json& wps = r.array("waypoints", true);
  if (wps.size() < 2) r.fail(r.at("waypoints"), "needs at least 2 waypoints");
  for (std::size_t i = 0; i < wps.size(); ++i) {
    const auto w = r.vecOf<2>(wps[i], r.at("waypoints") + "/" + std::to_string(i));
    if (!p.waypoints_m.empty() && (w - p.waypoints_m.back()).norm() < 1e-6)
      r.fail(r.at("waypoints") + "/" + std::to_string(i), "repeats the previous waypoint");
    p.waypoints_m.push_back(w);
  }
  r.finish();
  return p;
}

template <typename T, typename F>
void checkUnique(const std::vector<T>& items, const std::string& array_path, ObjectReader& root,
                 F name_of) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < items.size(); ++i)
    if (!names.insert(name_of(items[i])).second)
      root.fail(array_path + "/" + std::to_string(i) + "/name",
                "duplicate name \"" + name_of(items[i]) + "\"");
}

}  // namespace

Scenario parseScenario(std::string_view json_text, const std::string& source) {
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::exception& e) {
    // nlohmann's message carries line and column; keep only its description.
    std::string what = e.what();
    const auto pos = what.find("] ");
    throw ScenarioError(
        source, "", "malformed JSON: " + (pos == std::string::npos ? what : what.substr(pos + 2)));
  }

  Scenario s;
  s.source = source;
  ObjectReader root(doc, "", source);
  const std::string format = root.string("format", std::nullopt);
  if (format != "safeflight-scenario/1")
    root.fail("/format", "\"" + format + "\" is not a supported format (safeflight-scenario/1)");
  s.name = root.string("name", std::nullopt);
  s.description = root.string("description", std::string());
  s.seed = static_cast<std::uint64_t>(root.integer("seed", 1, 0, 2147483647));

  if (root.has("body")) {
    BodyParams b;
    readBody(root.object("body"), b);
    s.body = b;
  }
  if (root.has("body_ranges")) readBodyRanges(root.object("body_ranges"), s.body_ranges);
  if (root.has("vehicle")) readVehicle(root.object("vehicle"), s.vehicle);
  if (root.has("camera")) readCamera(root.object("camera"), s.camera);
  if (root.has("depth_noise")) readDepthNoise(root.object("depth_noise"), s.depth_noise);
  if (root.has("detector_noise"))
    readDetectorNoise(root.object("detector_noise"), s.detector_noise);
  if (root.has("pose_noise")) readPoseNoise(root.object("pose_noise"), s.pose_noise);

  {
    ObjectReader g = root.object("geofence");
    s.geofence = readBox(g);
    g.finish();
  }

  const json& statics = root.array("static", false);
  for (std::size_t i = 0; i < statics.size(); ++i) {
    ObjectReader r(statics[i], "/static/" + std::to_string(i), source);
    StaticObject o;
    o.name = r.string("name", std::nullopt);
    const std::string kind = r.string("kind", std::nullopt);
    const auto cls = objectClassFromString(kind);
    if (!cls ||
        (*cls != ObjectClass::kWall && *cls != ObjectClass::kPillar && *cls != ObjectClass::kBox))
      r.fail(r.at("kind"), "\"" + kind + "\" is not a static kind (wall, pillar, box)");
    o.cls = *cls;
    o.box = readBox(r);
    r.finish();
    s.statics.push_back(std::move(o));
  }
  checkUnique(s.statics, "/static", root, [](const StaticObject& o) { return o.name; });

  // The floor: a slab under z = 0, by default the geofence's footprint widened by 1 m
  // so that the camera sees floor up to the walls.
  if (root.has("floor")) {
    ObjectReader f = root.object("floor");
    const auto lo = f.vec<2>("min"), hi = f.vec<2>("max");
    if (!(lo.array() < hi.array()).all())
      f.fail(f.at("max"), "max must be greater than min on both axes");
    s.floor = {Eigen::Vector3d(lo.x(), lo.y(), -0.1), Eigen::Vector3d(hi.x(), hi.y(), 0.0)};
    f.finish();
  } else {
    s.floor = {Eigen::Vector3d(s.geofence.min.x() - 1.0, s.geofence.min.y() - 1.0, -0.1),
               Eigen::Vector3d(s.geofence.max.x() + 1.0, s.geofence.max.y() + 1.0, 0.0)};
  }

  const json& landmarks = root.array("landmarks", false);
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    ObjectReader r(landmarks[i], "/landmarks/" + std::to_string(i), source);
    Landmark l;
    l.name = r.string("name", std::nullopt);
    if (l.name.empty()) r.fail(r.at("name"), "must not be empty");
    l.position_m = r.vec<3>("position_m");
    if (!s.geofence.contains(l.position_m)) r.fail(r.at("position_m"), "is outside the geofence");
    l.description = r.string("description", std::string());
    r.finish();
    s.landmarks.push_back(std::move(l));
  }
  checkUnique(s.landmarks, "/landmarks", root, [](const Landmark& l) { return l.name; });

  const json& people = root.array("people", false);
  for (std::size_t i = 0; i < people.size(); ++i)
    s.people.push_back(readPerson(ObjectReader(people[i], "/people/" + std::to_string(i), source)));
  checkUnique(s.people, "/people", root, [](const PersonSpec& p) { return p.name; });

  {
    ObjectReader u = root.object("uav");
    s.start.position_m = u.vec<3>("start_m");
    if (!s.geofence.contains(s.start.position_m))
      u.fail(u.at("start_m"), "is outside the geofence");
    s.start.yaw_rad = geometry::deg2rad(u.number("start_yaw_deg", 0.0, -360.0, 360.0));
    if (u.has("goal_m")) {
      s.goal_m = u.vec<3>("goal_m");
      if (!s.geofence.contains(*s.goal_m)) u.fail(u.at("goal_m"), "is outside the geofence");
    }
    u.finish();
  }

  root.finish();
  return s;
}

Scenario loadScenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path, "", "cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ScenarioError(path, "", "cannot read the file");
  return parseScenario(text.str(), path);
}

}  // namespace sf::sim
