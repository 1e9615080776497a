// `safeflight bench missions`: whole missions, every phase flown, in every
// shipped scene (docs/benchmarks.md, "Missions").

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/detector_option.hpp"
#include "app/paths.hpp"
#include "bench/flight.hpp"
#include "bench/mission.hpp"
#include "bench/progress.hpp"
#include "bench/stats.hpp"
#include "skills/interpreter.hpp"
#include "skills/skill_library.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

namespace sf::app {

namespace {

/// The requests of a --say file: one per line; blank lines and lines starting
/// with '#' are skipped.
std::vector<std::string> readRequests(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw cli::UsageError("--say: cannot read '" + path + "'");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    const auto e = line.find_last_not_of(" \t\r");
    out.push_back(line.substr(b, e - b + 1));
  }
  if (out.empty()) throw cli::UsageError("--say: '" + path + "' holds no request");
  return out;
}

struct SceneRow {
  std::string scene;
  int missions = 0, success = 0, collisions = 0, collisions_static = 0, not_understood = 0;
  std::map<std::string, int> failed_by_cause, collisions_by_phase;
  std::map<std::string, double> min_clearance_m;
  /// Right (CountCheck::right()), and said exactly the people measured / in view.
  int counts = 0, counts_right = 0, counts_exact_in_range = 0, counts_exact_in_view = 0;
  double count_abs_error = 0.0;  ///< |said - people measured|
  std::vector<double> durations_s;
};

}  // namespace

int missionsBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench missions [options]",
      "Whole missions through the mission executor, as the server runs them, in every\n"
      "shipped scene: seeded varied scripts (a take-off, one to three steps among goto a\n"
      "landmark, move, scan and count, hover, turn and detect, then land or return\n"
      "home), the people's phases and the UAV's start varied by the seed. Per scene:\n"
      "success, collisions (and the phase of flight they happened in), failed missions\n"
      "by cause, count and detect against the people the camera had in view, the least\n"
      "clearance to people in each phase, and the mission time. With --say FILE the\n"
      "missions are the file's requests (one per line) read by the builtin interpreter.");
  p.option("scenario", "FILES", "comma-separated scenes (default: every scene in scenarios/)", "")
      .option("missions", "N", "missions per scene (seeds seed .. seed+N-1)", "10")
      .option("seed", "N", "first seed", "1")
      .option("say", "FILE", "requests in plain English, one per line, cycled over the missions",
              "")
      .option("detector", "KIND", kDetectorHelp, "sim")
      .flag("look-around", "turn the camera round while in place (docs/planner.md; off)")
      .flag("look-ahead-reach",
            "the way ahead is seen free only where no unseen person could have walked since "
            "(docs/planner.md; off)")
      .option("dynamic-margin", "M",
              "clearance kept to people's predicted prisms beyond the radii, in place of the "
              "autopilot's 0.1 m (for tuning)",
              "")
      .flag("no-reflex",
            "fly without the reflex (the motion primitive that steps aside when no plan and no "
            "escape is found; docs/planner.md), to compare")
      .flag("look-speed-cap",
            "cap the speed toward space never seen that the camera does not face "
            "(AutopilotParams::look_speed_cap, off; docs/planner.md), to compare")
      .option("turn-back", "WHAT",
              "people lost from view who may have turned back (AutopilotParams::turn_back, off; "
              "docs/planner.md): 'both' planned around and looked for, 'plan', 'look', or 'off'",
              "off")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const int missions = static_cast<int>(p.getInt("missions"));
  if (missions < 1 || missions > 500) throw cli::UsageError("--missions must be in [1, 500]");
  const auto seed0 = static_cast<std::uint64_t>(p.getInt("seed"));
  std::vector<std::string> files;
  if (p.get("scenario").empty()) {
    for (const auto& e : std::filesystem::directory_iterator(paths::resolve("scenarios")))
      if (e.path().extension() == ".json") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
  } else {
    std::stringstream list(p.get("scenario"));
    for (std::string item; std::getline(list, item, ',');) files.push_back(paths::resolve(item));
  }
  if (files.empty()) throw cli::UsageError("--scenario names no file");
  std::vector<sim::Scenario> scenes;
  for (const auto& f : files) scenes.push_back(sim::loadScenario(f));
  const std::vector<std::string> requests = p.get("say").empty()
                                                ? std::vector<std::string>{}
                                                : readRequests(paths::resolve(p.get("say")));
  bench::MissionRunOptions options;
  options.detector = detectorOption(p);
  options.look_around = p.has("look-around");
  options.look_ahead_reach = p.has("look-ahead-reach");
  options.use_reflex = !p.has("no-reflex");
  options.look_speed_cap = p.has("look-speed-cap");
  {
    const std::string tb = p.get("turn-back");
    if (tb != "both" && tb != "plan" && tb != "look" && tb != "off")
      throw cli::UsageError("--turn-back must be both, plan, look or off");
    options.turn_back_plan = tb == "both" || tb == "plan";
    options.turn_back_look = tb == "both" || tb == "look";
  }
  if (!p.get("dynamic-margin").empty()) {
    options.dynamic_margin_m = p.getDouble("dynamic-margin");
    if (options.dynamic_margin_m < 0.0 || options.dynamic_margin_m > 2.0)
      throw cli::UsageError("--dynamic-margin must be in [0, 2] m");
  }

  const auto wall0 = std::chrono::steady_clock::now();
  double sim_s = 0.0;
  bench::ProgressBar bar("missions", missions * static_cast<long>(scenes.size()));
  long done = 0;
  std::vector<SceneRow> rows;
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& scene0 : scenes) {
    SceneRow row;
    row.scene = scene0.name;
    for (int i = 0; i < missions; ++i) {
      const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(i);
      const sim::Scenario scene = bench::varied(scene0, seed);
      nlohmann::json script;
      std::string request;
      if (requests.empty()) {
        script = bench::randomMission(scene, seed);
      } else {
        request = requests[static_cast<std::size_t>(i) % requests.size()];
        skills::VehicleSnapshot landed;
        landed.position_m =
            Eigen::Vector3d(scene.start.position_m.x(), scene.start.position_m.y(), 0);
        landed.yaw_rad = scene.start.yaw_rad;
        landed.home_m = landed.position_m;
        const auto in =
            skills::interpret(request, skills::worldInfo(vehicle::siteOf(scene)), landed);
        if (!in.script) {
          ++row.not_understood;
          ++row.missions;
          ++row.failed_by_cause["not_understood"];
          runs.push_back({{"scene", scene.name},
                          {"seed", seed},
                          {"request", request},
                          {"reply", in.reply},
                          {"status", "not_understood"}});
          bar.update(++done);
          continue;
        }
        script = *in.script;
      }
      options.seed = seed;
      const bench::MissionOutcome o = bench::runMission(scene, script, options);
      sim_s += o.duration_s;
      ++row.missions;
      row.success += o.success();
      if (o.collision) {
        ++row.collisions;
        row.collisions_static += o.collision_static;
        ++row.collisions_by_phase[o.collision_phase];
      }
      if (!o.failure_cause.empty()) ++row.failed_by_cause[o.failure_cause];
      for (const auto& [phase, d] : o.min_clearance_m) {
        auto [it, fresh] = row.min_clearance_m.try_emplace(phase, d);
        if (!fresh) it->second = std::min(it->second, d);
      }
      for (const auto& c : o.counts) {
        ++row.counts;
        row.counts_right += c.right();
        row.counts_exact_in_range += c.said == c.in_range;
        row.counts_exact_in_view += c.said == c.in_view;
        row.count_abs_error += std::abs(c.said - c.in_range);
      }
      row.durations_s.push_back(o.duration_s);
      nlohmann::json run = o.toJson();
      run["scene"] = scene.name;
      run["seed"] = seed;
      run["script"] = script;
      if (!request.empty()) run["request"] = request;
      runs.push_back(run);
      bar.update(++done);
    }
    rows.push_back(std::move(row));
  }
  bar.finish();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  std::fprintf(stderr, "\n%-18s %4s %5s %10s  %-32s %-30s %11s %9s\n", "scene", "runs", "succ",
               "coll (wall)", "min clearance to people, m", "failed by cause", "counts right",
               "time med");
  std::fprintf(stderr, "%-18s %4s %5s %10s  %7s %7s %7s %7s\n", "", "", "", "", "takeoff", "cruise",
               "inplace", "landing");
  nlohmann::json jrows = nlohmann::json::array();
  SceneRow all;
  all.scene = "all";
  auto merge = [&](const SceneRow& r) {
    all.missions += r.missions;
    all.success += r.success;
    all.collisions += r.collisions;
    all.collisions_static += r.collisions_static;
    all.not_understood += r.not_understood;
    for (const auto& [k, n] : r.failed_by_cause) all.failed_by_cause[k] += n;
    for (const auto& [k, n] : r.collisions_by_phase) all.collisions_by_phase[k] += n;
    for (const auto& [k, d] : r.min_clearance_m) {
      auto [it, fresh] = all.min_clearance_m.try_emplace(k, d);
      if (!fresh) it->second = std::min(it->second, d);
    }
    all.counts += r.counts;
    all.counts_right += r.counts_right;
    all.counts_exact_in_range += r.counts_exact_in_range;
    all.counts_exact_in_view += r.counts_exact_in_view;
    all.count_abs_error += r.count_abs_error;
    all.durations_s.insert(all.durations_s.end(), r.durations_s.begin(), r.durations_s.end());
  };
  auto print = [&](const SceneRow& r) {
    std::string causes;
    for (const auto& [k, n] : r.failed_by_cause) causes += k + " " + std::to_string(n) + " ";
    if (causes.empty()) causes = "-";
    auto clear = [&](const char* phase) {
      const auto it = r.min_clearance_m.find(phase);
      char b[16];
      if (it == r.min_clearance_m.end())
        std::snprintf(b, sizeof b, "%7s", "-");
      else
        std::snprintf(b, sizeof b, "%7.2f", it->second);
      return std::string(b);
    };
    char counts[32];
    std::snprintf(counts, sizeof counts, "%d / %d", r.counts_right, r.counts);
    std::fprintf(stderr, "%-18s %4d %5d %5d (%d)   %s %s %s %s  %-30s %11s %7.1f s\n",
                 r.scene.c_str(), r.missions, r.success, r.collisions, r.collisions_static,
                 clear("takeoff").c_str(), clear("cruise").c_str(), clear("in_place").c_str(),
                 clear("landing").c_str(), causes.c_str(), counts,
                 bench::quantile(r.durations_s, 0.5));
    jrows.push_back({{"scene", r.scene},
                     {"missions", r.missions},
                     {"success", r.success},
                     {"collisions", r.collisions},
                     {"collisions_static", r.collisions_static},
                     {"collisions_by_phase", r.collisions_by_phase},
                     {"not_understood", r.not_understood},
                     {"failed_by_cause", r.failed_by_cause},
                     {"min_clearance_m", r.min_clearance_m},
                     {"counts", r.counts},
                     {"counts_right", r.counts_right},
                     {"counts_exact_in_range", r.counts_exact_in_range},
                     {"counts_exact_in_view", r.counts_exact_in_view},
                     {"count_mean_abs_error", r.counts ? r.count_abs_error / r.counts : 0.0},
                     {"mission_time_median_s", bench::quantile(r.durations_s, 0.5)}});
  };
  for (const auto& r : rows) {
    print(r);
    merge(r);
  }
  if (rows.size() > 1) print(all);
  std::string phases;
  for (const auto& [k, n] : all.collisions_by_phase) phases += " " + k + " " + std::to_string(n);
  std::fprintf(stderr,
               "collisions by phase:%s\n"
               "(clearance: surface to surface, least over the scene's missions; counts right:\n"
               " count and detect said no fewer people than the camera measured for 0.5 s or\n"
               " more over their window and no more than it measured at all, measured: 150\n"
               " pixels or more of them with a depth in a frame)\n"
               "detector: %s; looking round in place: %s; the way ahead against unseen people: "
               "%s; sim_time / wall_time = %.1f\n",
               phases.empty() ? " none" : phases.c_str(), vehicle::to_string(options.detector),
               options.look_around ? "on" : "off", options.look_ahead_reach ? "on" : "off",
               sim_s / wall_s);
  if (p.has("json"))
    std::cout << nlohmann::json{{"scenes", jrows},
                                {"runs", runs},
                                {"look_around", options.look_around},
                                {"look_ahead_reach", options.look_ahead_reach},
                                {"reflex", options.use_reflex},
                                {"look_speed_cap", options.look_speed_cap},
                                {"turn_back", p.get("turn-back")},
                                {"dynamic_margin_m", options.dynamic_margin_m >= 0.0
                                                         ? nlohmann::json(options.dynamic_margin_m)
                                                         : nlohmann::json()},
                                {"sim_speedup", sim_s / wall_s}}
                     .dump(2)
              << "\n";
  return 0;
}

}  // namespace sf::app
