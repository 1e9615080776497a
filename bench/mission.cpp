#include "bench/mission.hpp"

#include "skills/skill_library.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <stdexcept>

namespace sf::bench {

using nlohmann::json;

json MissionOutcome::toJson() const {
  json c = json::array();
  for (const auto& k : counts) {
    json people = json::array();
    for (const auto& p : k.people)
      people.push_back({{"person", p.index},
                        {"frames", p.frames},
                        {"frames_in_range", p.frames_in_range},
                        {"nearest_m", p.nearest_m}});
    c.push_back({{"skill", k.skill},
                 {"said", k.said},
                 {"in_view", k.in_view},
                 {"in_range", k.in_range},
                 {"in_range_sustained", k.in_range_sustained},
                 {"right", k.right()},
                 {"in_scene", k.in_scene},
                 {"people", people},
                 {"objects", k.objects}});
  }
  return {{"status", skills::to_string(status)},
          {"reason", reason},
          {"failure_cause", failure_cause},
          {"collision", collision},
          {"collision_static", collision_static},
          {"collision_phase", collision_phase},
          {"min_clearance_m", min_clearance_m},
          {"counts", c},
          {"duration_s", duration_s},
          {"timed_out", timed_out}};
}

std::string failureCause(const std::string& reason) {
  auto has = [&](const char* s) { return reason.find(s) != std::string::npos; };
  if (reason.empty()) return "";
  if (has("to take off")) return "takeoff_blocked";
  if (has("no clear place to land")) return "no_landing_place";
  if (has("descents aborted")) return "landing_aborted";
  if (has("battery")) return "battery";
  if (has("geofence") || has("altitude")) return "geofence";
  if (has("no safe trajectory") || has("planner")) return "planner";
  if (has("not done within") || has("time limit")) return "timeout";
  return "other";
}

namespace {

/// A person the camera has in view now: at least kMinPixels of their body in
/// the last frame's instance mask (the renderer's ground truth: in the field of
/// view, not hidden behind walls or other people); in range when that many of
/// those pixels have a depth (the depth camera's range is along its axis, so a
/// person at the edge of the view is measured farther away than one ahead).
struct PersonInView {
  bool in_range = false;
  double distance_m = 0.0;  ///< horizontal, from the UAV
};

std::map<int, PersonInView> peopleInView(const vehicle::SimVehicle& uav) {
  constexpr int kMinPixels = 150;
  const auto& world = uav.world();
  const auto& capture = uav.lastCapture();
  const auto& mask = capture.object_id;
  const auto& depth = capture.frame.depth_mm;
  const bool with_depth = depth.data.size() == mask.data.size();
  std::map<std::uint16_t, std::pair<int, int>> pixels;  // all, with a depth
  for (std::size_t k = 0; k < mask.data.size(); ++k)
    if (const std::uint16_t id = mask.data[k]) {
      auto& [all, measured] = pixels[id];
      ++all;
      measured += with_depth && depth.data[k] != 0;
    }
  std::map<int, PersonInView> out;
  for (std::size_t i = 0; i < world.people().size(); ++i) {
    const auto it = pixels.find(world.personObjectId(i));
    if (it == pixels.end() || it->second.first < kMinPixels) continue;
    out[static_cast<int>(i)] = {
        it->second.second >= kMinPixels,
        (world.people()[i].position_m - world.uav().position_m.head<2>()).norm()};
  }
  return out;
}

/// Who was in view over a window, frame by frame.
class InView {
 public:
  void add(const std::map<int, PersonInView>& now) {
    for (const auto& [i, seen] : now) {
      auto& p = people_[i];
      p.index = i;
      ++p.frames;
      p.frames_in_range += seen.in_range;
      p.nearest_m = std::min(p.nearest_m, seen.distance_m);
    }
  }
  void clear() { people_.clear(); }
  int inView() const { return static_cast<int>(people_.size()); }
  /// People measured (150+ pixels with a depth) in at least `frames` frames.
  int inRange(int frames = 1) const {
    return static_cast<int>(std::count_if(people_.begin(), people_.end(), [&](const auto& p) {
      return p.second.frames_in_range >= frames;
    }));
  }
  std::vector<CountCheck::Person> people() const {
    std::vector<CountCheck::Person> out;
    for (const auto& [i, p] : people_) out.push_back(p);
    return out;
  }

 private:
  std::map<int, CountCheck::Person> people_;
};

}  // namespace

MissionOutcome runMission(const sim::Scenario& scene, const json& script,
                          const MissionRunOptions& options) {
  vehicle::SimVehicleOptions vo;
  vo.seed = options.seed;
  vo.start_landed = true;
  vo.detector = options.detector;
  vo.autopilot.look_around = options.look_around;
  vo.autopilot.look_ahead_reach = options.look_ahead_reach;
  if (options.dynamic_margin_m >= 0.0) vo.autopilot.dynamic_margin_m = options.dynamic_margin_m;
  vo.autopilot.use_reflex = options.use_reflex;
  vo.autopilot.look_speed_cap = options.look_speed_cap;
  vo.autopilot.turn_back.plan_around = options.turn_back_plan;
  vo.autopilot.turn_back.look = options.turn_back_look;
  vo.autopilot.turn_back.enabled = options.turn_back_plan || options.turn_back_look;
  vehicle::SimVehicle uav(scene, vo);
  skills::MissionExecutor exec(uav, options.executor);
  const auto v = skills::validateScript(script, exec.world(), exec.snapshot());
  if (!v.ok())
    throw std::invalid_argument("the mission is invalid: " + skills::toString(v.problems));
  MissionOutcome out;
  if (!exec.start("bench", v.steps)) throw std::invalid_argument("the mission did not start");
  const double limit = uav.time() + v.expected_duration_s * 3.0 + 120.0;
  // People in view since the mission started, and during the scan under way
  // or last finished (what count and detect read).
  InView seen_mission, seen_scan, seen_scan_running;
  const int sustained_frames =
      static_cast<int>(std::ceil(CountCheck::kSustainedS * scene.camera.rate_hz));
  bool scanning = false;
  auto handle = [&](const std::vector<skills::MissionEvent>& events) {
    for (const auto& e : events) {
      if (e.type == "step_started" && e.skill == "scan") {
        scanning = true;
        seen_scan_running.clear();
      } else if (e.type == "step_finished" && e.skill == "scan") {
        scanning = false;
        seen_scan = seen_scan_running;
      } else if (e.type == "counted" || e.type == "detected") {
        CountCheck c;
        c.skill = e.type == "counted" ? "count" : "detect";
        c.said = e.data.value("count", 0);
        const bool from_scan = e.data.value("source", "") == "last scan";
        const InView& seen = from_scan ? seen_scan : seen_mission;
        c.in_view = seen.inView();
        c.in_range = seen.inRange();
        c.in_range_sustained = seen.inRange(sustained_frames);
        c.in_scene = static_cast<int>(uav.world().people().size());
        c.people = seen.people();
        c.objects = e.data.value("objects", json::array());
        out.counts.push_back(c);
      }
    }
  };
  handle(exec.takeEvents());
  while (exec.running() && uav.time() < limit) {
    const std::string phase = exec.activity();
    handle(exec.tick());
    const auto now = peopleInView(uav);
    seen_mission.add(now);
    if (scanning) seen_scan_running.add(now);
    if (phase == "ground") continue;  // before take-off or after touchdown: not flying
    const sim::Clearance c = uav.clearance();
    if (!uav.world().people().empty()) {
      auto [it, fresh] = out.min_clearance_m.try_emplace(phase, c.to_people_m);
      if (!fresh) it->second = std::min(it->second, c.to_people_m);
    }
    if (c.collision() && !out.collision) {
      out.collision = true;
      out.collision_phase = phase;
    }
    out.collision_static |= c.to_static_m <= 0.0;
  }
  if (exec.running()) {
    out.timed_out = true;
    exec.cancel("the run's time limit was reached");
    handle(exec.tick());
  }
  const auto& rep = exec.report();
  out.status = rep.status;
  out.reason = rep.reason;
  out.failure_cause =
      out.status == skills::MissionStatus::kSucceeded ? "" : failureCause(rep.reason);
  out.duration_s = rep.ended_s - rep.started_s;
  return out;
}

json randomMission(const sim::Scenario& scene, std::uint64_t seed) {
  // The scene's name in the seed: each scene its own draw.
  std::uint64_t h = 1469598103934665603ULL;
  for (const char ch : scene.name) h = (h ^ static_cast<unsigned char>(ch)) * 1099511628211ULL;
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + h);
  auto uniform = [&](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng);
  };
  auto pick = [&](int n) {
    return static_cast<int>(std::uniform_int_distribution<int>(0, n - 1)(rng));
  };
  const vehicle::Site site = vehicle::siteOf(scene);
  const skills::WorldInfo world = skills::worldInfo(site);
  skills::VehicleSnapshot landed;
  landed.flying = false;
  landed.position_m = Eigen::Vector3d(scene.start.position_m.x(), scene.start.position_m.y(), 0.0);
  landed.yaw_rad = scene.start.yaw_rad;
  landed.home_m = landed.position_m;
  static const char* kDirections[] = {"forward", "back", "left", "right"};
  for (int attempt = 0; attempt < 50; ++attempt) {
    json steps = json::array();
    const double alt = std::array<double, 3>{1.0, 1.2, 1.5}[static_cast<std::size_t>(pick(3))];
    steps.push_back({{"skill", "takeoff"}, {"altitude_m", alt}});
    const int middle = 1 + pick(3);
    for (int k = 0; k < middle; ++k) {
      switch (pick(6)) {
        case 0:
        case 1:
          if (!scene.landmarks.empty())
            steps.push_back({{"skill", "goto"},
                             {"landmark", scene
                                              .landmarks[static_cast<std::size_t>(
                                                  pick(static_cast<int>(scene.landmarks.size())))]
                                              .name}});
          break;
        case 2:
          steps.push_back({{"skill", "move"},
                           {"direction", kDirections[pick(4)]},
                           {"distance_m", std::round(uniform(1.0, 3.0) * 2) / 2}});
          break;
        case 3:
          steps.push_back({{"skill", "scan"}, {"sweep_deg", pick(2) ? 360 : 180}});
          if (pick(2)) steps.push_back({{"skill", "count"}, {"class", "person"}});
          break;
        case 4:
          if (pick(2))
            steps.push_back({{"skill", "hover"}, {"duration_s", std::round(uniform(2.0, 5.0))}});
          else
            steps.push_back({{"skill", "turn"}, {"yaw_deg", pick(2) ? 90 : -90}});
          break;
        default:
          steps.push_back({{"skill", "detect"}, {"class", "person"}});
          break;
      }
    }
    steps.push_back({{"skill", pick(2) ? "land" : "return_home"}});
    const json script = {{"version", 1}, {"steps", steps}};
    if (skills::validateScript(script, world, landed).ok()) return script;
  }
  return {{"version", 1},
          {"steps", json::array({{{"skill", "takeoff"}},
                                 {{"skill", "hover"}, {"duration_s", 2}},
                                 {{"skill", "land"}}})}};
}

}  // namespace sf::bench
