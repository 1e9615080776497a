// `safeflight fly`: one headless flight with the full pipeline, its events as
// they happen, and optionally a per-frame log that tools and the web page can
// replay.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/commands/flight_log.hpp"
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
    *log_out << flightLogHeader(scenario, o.seed, o.static_baseline ? "static" : "full",
                                vehicle::to_string(o.detector), o.goal.value_or(*scenario.goal_m))
                    .dump()
             << "\n";
  }
  long frames = 0;
  const FlightResult r = fly(scenario, o,
                             [&](const sim::World& w, const autopilot::Autopilot& a,
                                 const std::vector<autopilot::Event>& events) {
                               for (const auto& e : events)
                                 std::printf("[%6.2f s] %s\n", e.t_s, describe(e).c_str());
                               if (!log_out) return;
                               *log_out << flightLogFrame(w, a, events, frames++).dump() << "\n";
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
