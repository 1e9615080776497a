// `safeflight fly`: one headless flight with the full pipeline, its events as
// they happen, and optionally a per-frame log that tools and the web page can
// replay.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/detector_option.hpp"
#include "app/paths.hpp"
#include "bench/flight.hpp"
#include "server/agent/atomic_file.hpp"
#include "server/agent/drawing.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>

namespace sf::app {

using namespace sf::bench;

namespace {

nlohmann::json vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
nlohmann::json vec(const Eigen::Vector2d& v) {
  return {v.x(), v.y()};
}

nlohmann::json curve(const geometry::UniformBspline& b) {
  nlohmann::json cps = nlohmann::json::array();
  for (const auto& q : b.controlPoints()) cps.push_back(vec(q));
  return {
      {"start_s", b.startTime()}, {"knot_interval_s", b.knotInterval()}, {"control_points", cps}};
}

std::string describe(const autopilot::Event& e) {
  char buf[200];
  switch (e.type) {
    case autopilot::EventType::kPersonDetected:
      std::snprintf(buf, sizeof buf, "person %d detected at (%.1f, %.1f), walking %.1f m/s",
                    e.track_id, e.where.x(), e.where.y(), e.speed_mps);
      break;
    case autopilot::EventType::kCollisionPredicted:
      std::snprintf(buf, sizeof buf, "collision predicted%s; replanning",
                    e.track_id >= 0 ? " with a person" : "");
      break;
    case autopilot::EventType::kNoSafeTrajectory:
      std::snprintf(buf, sizeof buf, "no safe trajectory: braking to a hover at (%.1f, %.1f, %.1f)",
                    e.where.x(), e.where.y(), e.where.z());
      break;
    default:
      std::snprintf(buf, sizeof buf, "%s", autopilot::to_string(e.type));
  }
  return buf;
}

}  // namespace

int fly(const Args& args) {
  cli::ArgParser p(
      "safeflight fly --scenario FILE [--goal X,Y,Z] [options]",
      "Flies one scenario headless (simulated time, as fast as it computes) to the goal\n"
      "with perception and planning, printing events as they happen and the outcome.\n"
      "--record writes a per-frame log (JSON lines: UAV state, people, tracks, the\n"
      "trajectory, events) for replay. Exit code 0 only when the goal was reached\n"
      "without collision or freezing.");
  p.option("scenario", "FILE", "scenario JSON file")
      .option("goal", "X,Y,Z", "goal (default: the scenario's)", "")
      .option("seed", "N", "seed", "1")
      .option("record", "FILE", "write the per-frame log here", "")
      .option("people-speed", "MPS", "every pedestrian walks at this speed (bench max-speed)", "")
      .flag("varied", "vary the people's phase and the start by the seed (the benchmarks' trials)")
      .flag("static-baseline", "people as static map content, no prediction")
      .option("detector", "KIND", kDetectorHelp, "sim")
      .flag("udepth", "the same as --detector udepth");
  if (!p.parse(args, std::cout)) return 0;
  sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  FlightOptions o;
  o.seed = static_cast<std::uint64_t>(p.getInt("seed"));
  if (!p.get("people-speed").empty()) {
    const double v = p.getDouble("people-speed");
    if (v < 0 || v > 10) throw cli::UsageError("--people-speed must be in [0, 10]");
    for (auto& person : scenario.people) person.speed_mps = v;
  }
  if (p.has("varied")) scenario = varied(scenario, o.seed);
  o.static_baseline = p.has("static-baseline");
  o.detector = p.has("udepth") ? vehicle::SimDetectorKind::kUDepth : detectorOption(p);
  if (!p.get("goal").empty()) {
    const auto g = p.getDoubles("goal", 3);
    o.goal = Eigen::Vector3d(g[0], g[1], g[2]);
    if (!scenario.geofence.contains(*o.goal))
      throw cli::UsageError("--goal is outside the scenario's geofence");
  } else if (!scenario.goal_m) {
    throw cli::UsageError("the scenario has no goal; give --goal X,Y,Z");
  }
  // The log takes its name only when the flight is over (a page replaying it
  // never reads half a log).
  std::optional<server::AtomicFile> record;
  if (!p.get("record").empty()) record.emplace(p.get("record"));
  std::ostream* log_out = record ? &record->stream() : nullptr;
  if (log_out) {
    std::ostream& log = *log_out;
    nlohmann::json statics = nlohmann::json::array();
    for (const auto& s : scenario.statics)
      statics.push_back({{"name", s.name},
                         {"kind", sim::to_string(s.cls)},
                         {"min", vec(s.box.min)},
                         {"max", vec(s.box.max)}});
    log << nlohmann::json{{"format", "safeflight-flight-log/1"},
                          {"scenario", scenario.name},
                          {"seed", o.seed},
                          {"planner", o.static_baseline ? "static" : "full"},
                          {"detector", vehicle::to_string(o.detector)},
                          {"goal", vec(o.goal.value_or(*scenario.goal_m))},
                          {"geofence",
                           {{"min", vec(scenario.geofence.min)},
                            {"max", vec(scenario.geofence.max)}}},
                          {"static", statics},
                          {"camera",
                           {{"hfov_deg", scenario.camera.hfov_deg},
                            {"max_range_m", scenario.camera.max_range_m}}}}
               .dump()
        << "\n";
  }
  long frames = 0;
  const FlightResult r =
      fly(scenario, o,
          [&](const sim::World& w, const autopilot::Autopilot& a,
              const std::vector<autopilot::Event>& events) {
            for (const auto& e : events) std::printf("[%6.2f s] %s\n", e.t_s, describe(e).c_str());
            if (!log_out) return;
            nlohmann::json frame;
            frame["t"] = w.time();
            frame["uav"] = {{"p", vec(w.uav().position_m)},
                            {"v", vec(w.uav().velocity_mps)},
                            {"yaw", w.uav().yaw_rad}};
            frame["mode"] = autopilot::to_string(a.mode());
            nlohmann::json people = nlohmann::json::array();
            for (std::size_t i = 0; i < w.people().size(); ++i)
              people.push_back({{"name", w.scenario().people[i].name},
                                {"p", vec(w.people()[i].position_m)},
                                {"v", vec(w.people()[i].velocity_mps)}});
            frame["people"] = people;
            nlohmann::json tracks = nlohmann::json::array();
            for (const auto& t : a.perception().tracker().tracks())
              tracks.push_back({{"id", t.id},
                                {"status", perception::to_string(t.status)},
                                {"motion", perception::to_string(t.motion)},
                                {"p", vec(t.positionAt(w.time()))},
                                {"v", vec(t.kf.velocity())},
                                {"width", t.width_m},
                                {"height", t.height_m}});
            frame["tracks"] = tracks;
            if (!a.trajectory().empty()) frame["trajectory"] = curve(a.trajectory());
            if (a.lastTimings().planned && a.lastPlan().status != planning::PlanStatus::kNoPath)
              frame["search"] = curve(a.lastPlan().search_trajectory);
            if (!a.lastObstacles().empty())
              frame["predictions"] = server::predictionsJson(a.lastObstacles());
            if (a.route()) frame["route"] = server::pointsJson(a.route().points);
            if (const auto points = a.wayOut(w.time()); !points.empty()) {
              std::vector<Eigen::Vector3d> way_out;
              for (const auto& q : points) way_out.push_back(q.p);
              frame["way_out"] = server::pointsJson(way_out);
            }
            if (frames % 15 == 0) {  // the static map and possible unseen people twice a second
              frame["map"] = server::occupiedCellsJson(a.perception().localMap());
              if (!a.phantoms().empty())
                frame["unseen"] = server::pointsJson(a.phantoms().sources());
            }
            ++frames;
            if (!a.lastRefusal().empty()) frame["refusal"] = a.lastRefusal();
            frame["clearance_m"] = w.clearance().to_people_m;
            nlohmann::json ev = nlohmann::json::array();
            for (const auto& e : events)
              ev.push_back({{"type", autopilot::to_string(e.type)},
                            {"track", e.track_id},
                            {"text", describe(e)}});
            frame["events"] = ev;
            *log_out << frame.dump() << "\n";
          });
  char off[96];
  std::snprintf(off, sizeof off, "arrived by its estimate, %.2f m off in truth (odometry drift)",
                r.goal_error_m);
  std::printf("%s: %s after %.1f s, path %.1f m, min clearance to people %.2f m%s\n",
              scenario.name.c_str(),
              r.success()   ? "goal reached"
              : r.collision ? "COLLISION"
              : r.off_goal  ? off
                            : "froze (did not reach the goal)",
              r.sim_s, r.path_length_m, r.min_person_clearance_m,
              record ? (", log in " + p.get("record")).c_str() : "");
  if (record) record->commit();
  return r.success() ? 0 : 1;
}

}  // namespace sf::app
