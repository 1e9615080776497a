// The paper's planning experiments (docs/benchmarks.md §2-4):
//   safeflight bench max-speed  (Table 2)
//   safeflight bench scenes     (Table 3)
//   safeflight bench cycle      (time of one perception step and one planning cycle)

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/detector_option.hpp"
#include "app/paths.hpp"
#include "bench/flight.hpp"
#include "bench/progress.hpp"
#include "bench/stats.hpp"
#include "bench/svg.hpp"
#include "server/agent/atomic_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace sf::app {

using namespace sf::bench;

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void writeFile(const std::string& path, const std::string& text) {
  server::writeFileAtomically(path, text);
}

const char* methodName(bool static_baseline) {
  return static_baseline ? "static" : "full";
}

// --planner full|static|both: the methods a bench flies.
std::vector<bool> plannerOption(const cli::ArgParser& p) {
  const std::string v = p.get("planner");
  if (v == "both") return {false, true};
  if (v == "full") return {false};
  if (v == "static") return {true};
  throw cli::UsageError("--planner must be full, static or both, not '" + v + "'");
}

}  // namespace

int maxSpeedBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench max-speed [options]",
      "Paper Table 2: the pedestrian walks back and forth in the corridor at speed v,\n"
      "from 0 up by --step; at each v one trial per seed (a seed sets the noise, the\n"
      "pedestrian's start phase and the UAV's start, as in bench scenes). A method's result is "
      "the\n"
      "largest v with no collision in any trial at any speed up to v. Both the full\n"
      "planner and the static baseline (people as static map content, no prediction).\n"
      "A method stops at its first collision unless --all-speeds.");
  p.option("scenario", "FILE", "corridor scenario", "scenarios/corridor.json")
      .option("trials", "N", "seeds per speed (seeds seed .. seed+N-1)", "5")
      .option("seed", "N", "first seed", "1")
      .option("step", "MPS", "speed increment", "0.1")
      .option("max", "MPS", "highest speed tried", "3.5")
      .option("plot", "FILE.svg", "pedestrian speed vs minimum clearance", "")
      .option("detector", "KIND", kDetectorHelp, "sim")
      .option("planner", "WHICH", "full, static or both", "both")
      .flag("all-speeds", "keep going after a method's first collision")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const int trials = static_cast<int>(p.getInt("trials"));
  const double step = p.getDouble("step"), vmax = p.getDouble("max");
  const auto seed0 = static_cast<std::uint64_t>(p.getInt("seed"));
  if (trials < 1 || trials > 100) throw cli::UsageError("--trials must be in [1, 100]");
  if (step <= 0 || vmax < 0 || vmax > 10)
    throw cli::UsageError("--step must be > 0 and --max in [0, 10]");
  const sim::Scenario base = sim::loadScenario(paths::resolve(p.get("scenario")));
  const int speeds = static_cast<int>(std::floor(vmax / step + 1e-9)) + 1;

  struct Run {
    double speed;
    std::uint64_t seed;
    bool collision, freeze;
    double min_clearance;
  };
  struct Method {
    bool static_baseline;
    std::vector<Run> runs;
    double max_speed = -1;
    int freezes = 0;
    bool stopped = false;
  };
  const vehicle::SimDetectorKind detector = detectorOption(p);
  std::vector<Method> methods;
  for (bool baseline : plannerOption(p)) methods.push_back({baseline, {}});
  const auto wall0 = Clock::now();
  double sim_s = 0;
  ProgressBar bar("max-speed", static_cast<long>(methods.size()) * speeds * trials);
  long done = 0;
  for (int k = 0; k < speeds; ++k) {
    const double v = k * step;
    sim::Scenario s = base;
    for (auto& person : s.people) person.speed_mps = v;
    for (Method& m : methods) {
      if (m.stopped) {
        done += trials;
        continue;
      }
      bool collided = false;
      for (int i = 0; i < trials; ++i) {
        FlightOptions o;
        o.seed = seed0 + static_cast<std::uint64_t>(i);
        o.static_baseline = m.static_baseline;
        o.detector = detector;
        const FlightResult r = fly(varied(s, o.seed), o);
        sim_s += r.sim_s;
        m.runs.push_back({v, o.seed, r.collision, r.freeze, r.min_person_clearance_m});
        collided |= r.collision;
        m.freezes += r.freeze;
        bar.update(++done);
      }
      if (collided) {
        if (m.max_speed < 0) m.max_speed = std::max(0.0, v - step);
        if (!p.has("all-speeds")) m.stopped = true;
      }
    }
  }
  bar.finish();
  for (Method& m : methods)
    if (m.max_speed < 0) m.max_speed = (speeds - 1) * step;  // no collision up to the top speed
  const double wall_s = secondsSince(wall0);

  std::fprintf(stderr, "\n%-8s %10s %12s %10s %10s\n", "speed", "method", "collisions", "freezes",
               "min clear");
  for (int k = 0; k < speeds; ++k) {
    const double v = k * step;
    for (const Method& m : methods) {
      int c = 0, f = 0, n = 0;
      double mc = 1e9;
      for (const Run& r : m.runs)
        if (std::abs(r.speed - v) < 1e-9) {
          ++n;
          c += r.collision;
          f += r.freeze;
          mc = std::min(mc, r.min_clearance);
        }
      if (n)
        std::fprintf(stderr, "%-8.2f %10s %9d/%d %10d %9.2f m\n", v, methodName(m.static_baseline),
                     c, n, f, mc);
    }
  }
  std::fprintf(stderr, "\n%-26s %s\n", "method", "max pedestrian speed without collision");
  std::fprintf(stderr, "%-26s %.1f m/s\n%-26s %.1f m/s\n", "EGO-Planner (paper)", 0.8,
               "paper's system", 1.7);
  for (const Method& m : methods)
    std::fprintf(stderr, "%-26s %.1f m/s (%d freezes)\n",
                 m.static_baseline ? "static baseline (ours)" : "full planner (ours)", m.max_speed,
                 m.freezes);
  std::fprintf(stderr,
               "detector: %s; goal >= 3.0 m/s with zero freezing; sim_time / wall_time = %.1f\n",
               vehicle::to_string(detector), sim_s / wall_s);

  if (!p.get("plot").empty()) {
    Svg svg(0, -0.5, std::max(1.0, vmax), 2.0, 640, 400);
    svg.axes(0.5, 0.5, "pedestrian speed (m/s)", "minimum clearance (m)");
    svg.polyline({{0, 0}, {std::max(1.0, vmax), 0}}, "#999", 1, "4 3");
    for (const Method& m : methods)
      for (const Run& r : m.runs)
        svg.circle(r.speed + (m.static_baseline ? 0.02 : -0.02), std::max(-0.5, r.min_clearance),
                   r.collision ? 4 : 3, m.static_baseline ? "#d62728" : "#1f77b4");
    svg.text(60, 20, "blue: full planner, red: static baseline; below 0 = collision", 12);
    writeFile(p.get("plot"), svg.str());
  }
  if (p.has("json")) {
    nlohmann::json ms = nlohmann::json::array();
    for (const Method& m : methods) {
      nlohmann::json runs = nlohmann::json::array();
      for (const Run& r : m.runs)
        runs.push_back({{"speed_mps", r.speed},
                        {"seed", r.seed},
                        {"collision", r.collision},
                        {"freeze", r.freeze},
                        {"min_clearance_m", r.min_clearance}});
      ms.push_back({{"planner", methodName(m.static_baseline)},
                    {"max_speed_mps", m.max_speed},
                    {"freezes", m.freezes},
                    {"runs", runs}});
    }
    std::cout << nlohmann::json{{"methods", ms},
                                {"detector", vehicle::to_string(detector)},
                                {"sim_speedup", sim_s / wall_s}}
                     .dump(2)
              << "\n";
  }
  return 0;
}

namespace {

// One trial's top-down picture: walls, people's true paths, the UAV's path, and
// at a few replans the searched (blue) and optimized (red) curves with the
// predicted prisms (green).
std::string topDown(const sim::Scenario& s, const FlightOptions& o) {
  Svg svg(s.floor.min.x(), s.floor.min.y(), s.floor.max.x(), s.floor.max.y(), 900,
          static_cast<int>(900 * (s.floor.max.y() - s.floor.min.y()) /
                           (s.floor.max.x() - s.floor.min.x())) +
              40,
          20);
  for (const auto& w : s.statics)
    svg.rect(w.box.min.x(), w.box.min.y(), w.box.max.x(), w.box.max.y(), "#bbb");
  std::vector<Eigen::Vector2d> flown;
  int snapshots = 0;
  double last_snapshot = -10;
  fly(s, o,
      [&](const sim::World& w, const autopilot::Autopilot& a,
          const std::vector<autopilot::Event>&) {
        flown.push_back(w.uav().position_m.head<2>());
        if (snapshots < 4 && !a.lastObstacles().empty() && a.lastTimings().planned &&
            w.time() - last_snapshot > 1.5 &&
            a.lastPlan().status != planning::PlanStatus::kNoPath) {
          ++snapshots;
          last_snapshot = w.time();
          for (const auto& ob : a.lastObstacles())
            for (std::size_t j = 0; j < ob.segment_hulls.size(); j += 4)
              svg.polygon(ob.segment_hulls[j].footprint, "#2ca02c", "none", 0.12);
          auto curve = [&](const geometry::UniformBspline& b, const std::string& colour) {
            std::vector<Eigen::Vector2d> pts;
            for (double t = b.startTime(); t <= b.endTime(); t += 0.05)
              pts.push_back(b.position(t).head<2>());
            svg.polyline(pts, colour, 1.5);
          };
          curve(a.lastPlan().search_trajectory, "#1f77b4");
          curve(a.lastPlan().trajectory, "#d62728");
          for (const auto& person : w.people())
            svg.circle(person.position_m.x(), person.position_m.y(), 5, "#2ca02c");
          svg.circle(w.uav().position_m.x(), w.uav().position_m.y(), 4, "#000");
        }
      });
  svg.polyline(flown, "#000", 2.0, "5 3");
  svg.text(
      25, 15,
      s.name + ": flown (black dashed), searched (blue), optimized (red), predicted people (green)",
      12);
  return svg.str();
}

}  // namespace

int scenesBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench scenes [options]",
      "Paper Table 3: trials per scene and method (seeds vary the pedestrians' start\n"
      "phase and the UAV's start by up to 0.3 m): collision / freezing / success, the\n"
      "arrivals off the goal in truth (the odometry's drift), and\n"
      "minimum and mean distance to pedestrians, time to goal (and its ratio to the\n"
      "straight line at full speed: the cost of safety), path length, planning time.\n"
      "Full planner and static baseline. --suite flies every shipped scene with a goal.");
  p.option("scenario", "FILES", "comma-separated scenes",
           "scenarios/scene1.json,scenarios/scene2.json")
      .flag("suite", "every scene in scenarios/ that has a goal (instead of --scenario)")
      .option("trials", "N", "trials per scene and method (seeds seed .. seed+N-1)", "15")
      .option("seed", "N", "first seed", "1")
      .option("plot", "FILE.svg",
              "top-down view of the first trial of the last scene (full planner)", "")
      .option("detector", "KIND", kDetectorHelp, "sim")
      .option("planner", "WHICH", "full, static or both", "both")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const int trials = static_cast<int>(p.getInt("trials"));
  if (trials < 1 || trials > 200) throw cli::UsageError("--trials must be in [1, 200]");
  const auto seed0 = static_cast<std::uint64_t>(p.getInt("seed"));
  std::vector<sim::Scenario> scenes;
  if (p.has("suite")) {
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(paths::resolve("scenarios")))
      if (e.path().extension() == ".json") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      sim::Scenario s = sim::loadScenario(f);
      if (s.goal_m) scenes.push_back(std::move(s));
    }
  } else {
    std::stringstream list(p.get("scenario"));
    for (std::string item; std::getline(list, item, ',');)
      scenes.push_back(sim::loadScenario(paths::resolve(item)));
  }
  if (scenes.empty()) throw cli::UsageError("--scenario names no file");
  const vehicle::SimDetectorKind detector = detectorOption(p);
  const std::vector<bool> planners = plannerOption(p);

  const auto wall0 = Clock::now();
  double sim_s = 0;
  ProgressBar bar("scenes",
                  static_cast<long>(planners.size()) * trials * static_cast<long>(scenes.size()));
  long done = 0;
  nlohmann::json rows = nlohmann::json::array();
  std::fprintf(stderr, "\n");
  struct Row {
    std::string line;
  };
  std::vector<std::string> lines;
  for (const auto& scene : scenes) {
    for (bool baseline : planners) {
      int collisions = 0, freezes = 0, successes = 0, wall_hits = 0, off_goal = 0;
      double min_d = 1e9, mean_d = 0, ttg = 0, len = 0, ttg_ratio = 0;
      std::vector<double> planning;
      for (int i = 0; i < trials; ++i) {
        const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(i);
        FlightOptions o;
        o.seed = seed;
        o.static_baseline = baseline;
        o.detector = detector;
        const FlightResult r = fly(varied(scene, seed), o);
        sim_s += r.sim_s;
        collisions += r.collision;
        wall_hits += r.collision && r.min_static_clearance_m <= 0.0;
        freezes += r.freeze;
        off_goal += r.off_goal;
        successes += r.success();
        min_d = std::min(min_d, r.min_person_clearance_m);
        mean_d += r.mean_person_distance_m / trials;
        if (r.success()) {
          ttg += r.time_to_goal_s;
          len += r.path_length_m;
          // The straight line from this trial's start at the vehicle's top speed.
          const sim::Scenario v = varied(scene, seed);
          const Eigen::Vector3d goal =
              scene.goal_m.value_or(scene.start.position_m + Eigen::Vector3d(5, 0, 0));
          const double straight_s =
              (goal - v.start.position_m).norm() / scene.vehicle.max_speed_mps;
          ttg_ratio += r.time_to_goal_s / straight_s;
        }
        planning.insert(planning.end(), r.planning_ms.begin(), r.planning_ms.end());
        bar.update(++done);
      }
      const double n_ok = std::max(1, successes);
      rows.push_back({{"scene", scene.name},
                      {"planner", methodName(baseline)},
                      {"trials", trials},
                      {"detector", vehicle::to_string(detector)},
                      {"collision", collisions},
                      {"collision_static", wall_hits},
                      {"freezing", freezes},
                      {"off_goal", off_goal},
                      {"success", successes},
                      {"min_distance_m", min_d},
                      {"mean_distance_m", mean_d},
                      {"time_to_goal_s", ttg / n_ok},
                      {"time_to_goal_vs_straight", ttg_ratio / n_ok},
                      {"path_length_m", len / n_ok},
                      {"planning_ms",
                       {{"median", quantile(planning, 0.5)}, {"p99", quantile(planning, 0.99)}}}});
      char buf[256];
      std::snprintf(
          buf, sizeof buf,
          "%-15s %-7s %3d / %3d / %3d %6d %4d %8.2f m %7.2f m %6.1f s %5.2fx %7.1f m %7.2f / %6.2f "
          "ms",
          scene.name.c_str(), methodName(baseline), collisions, freezes, successes, wall_hits,
          off_goal, min_d, mean_d, ttg / n_ok, ttg_ratio / n_ok, len / n_ok,
          quantile(planning, 0.5), quantile(planning, 0.99));
      lines.push_back(buf);
    }
  }
  bar.finish();
  const double wall_s = secondsSince(wall0);
  std::fprintf(stderr, "\n%-15s %-7s %-17s %6s %4s %10s %9s %15s %9s %18s\n", "scene", "method",
               "coll / frz / succ", "walls", "off", "min dist", "mean dist", "to goal (/line)",
               "path", "planning med/p99");
  for (const auto& l : lines) std::fprintf(stderr, "%s\n", l.c_str());
  std::fprintf(
      stderr,
      "paper (EGO-Planner | ours): Scene I 13/0/2 | 0/0/15, Scene II 15/0/0 | 3/0/12; goal 0/0/15 "
      "both\n"
      "(distances are surface to surface, min over trials; time and path over successful trials;\n"
      " /line: time to goal over the straight line at full speed; off: arrived by the vehicle's\n"
      " estimate but more than 0.3 m from the goal in truth, the odometry's drift)\n"
      "detector: %s; sim_time / wall_time = %.1f\n",
      vehicle::to_string(detector), sim_s / wall_s);
  if (!p.get("plot").empty()) {
    FlightOptions o;
    o.seed = seed0;
    o.detector = detector;
    writeFile(p.get("plot"), topDown(varied(scenes.back(), seed0), o));
  }
  if (p.has("json"))
    std::cout << nlohmann::json{{"scenes", rows}, {"sim_speedup", sim_s / wall_s}}.dump(2) << "\n";
  return 0;
}

int cycleBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench cycle [options]",
      "Wall time of (a) perception per frame and (b) one planning cycle (distance field,\n"
      "search, optimization) over Scene II trials with the full planner,\n"
      "single-threaded; and (a)+(b) per frame over the 33.3 ms camera period. Flown\n"
      "twice: with SimDetector (its reading of the instance mask happens in the\n"
      "simulator and is not timed) and with UDepthDetector (detection from the depth\n"
      "image, timed whole).");
  p.option("scenario", "FILE", "scene", "scenarios/scene2.json")
      .option("trials", "N", "trials per detector (seeds seed .. seed+N-1)", "5")
      .option("seed", "N", "first seed", "1")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const int trials = static_cast<int>(p.getInt("trials"));
  if (trials < 1 || trials > 200) throw cli::UsageError("--trials must be in [1, 200]");
  const auto seed0 = static_cast<std::uint64_t>(p.getInt("seed"));
  const sim::Scenario scene = sim::loadScenario(paths::resolve(p.get("scenario")));
  struct Timings {
    std::vector<double> perception, planning, per_frame, look_around;
  };
  Timings with_sim, with_udepth;
  const auto wall0 = Clock::now();
  double sim_s = 0;
  ProgressBar bar("cycle", 2L * trials);
  long done = 0;
  for (bool udepth : {false, true}) {
    Timings& tm = udepth ? with_udepth : with_sim;
    for (int i = 0; i < trials; ++i) {
      const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(i);
      FlightOptions o;
      o.seed = seed;
      o.detector = udepth ? vehicle::SimDetectorKind::kUDepth : vehicle::SimDetectorKind::kSim;
      const FlightResult r =
          fly(varied(scene, seed), o,
              [&](const sim::World&, const autopilot::Autopilot& a,
                  const std::vector<autopilot::Event>&) {
                const auto& t = a.lastTimings();
                tm.per_frame.push_back(t.perception_ms + (t.planned ? t.planning_ms : 0.0) +
                                       t.reach_ms);
                if (t.reach_ms > 0.0) tm.look_around.push_back(t.reach_ms);
              });
      sim_s += r.sim_s;
      tm.perception.insert(tm.perception.end(), r.perception_ms.begin(), r.perception_ms.end());
      tm.planning.insert(tm.planning.end(), r.planning_ms.begin(), r.planning_ms.end());
      bar.update(++done);
    }
  }
  bar.finish();
  const double wall_s = secondsSince(wall0);
  auto summary = [](const std::vector<double>& v) {
    return nlohmann::json{{"median", quantile(v, 0.5)},
                          {"p90", quantile(v, 0.9)},
                          {"p99", quantile(v, 0.99)},
                          {"max", quantile(v, 1.0)},
                          {"count", v.size()}};
  };
  const double period_ms = 1000.0 / scene.camera.rate_hz;
  auto ratio = [&](const Timings& t) {
    return (quantile(t.perception, 0.5) + quantile(t.planning, 0.5)) / period_ms;
  };
  std::fprintf(stderr, "\n%-44s %8s %8s %8s %8s %8s\n", "", "median", "p90", "p99", "max", "count");
  for (const auto& [name, v] :
       {std::pair<const char*, const std::vector<double>*>{
            "SimDetector: perception (ms/frame, no det.)", &with_sim.perception},
        {"SimDetector: planning (ms/cycle)", &with_sim.planning},
        {"SimDetector: look around (ms/update)", &with_sim.look_around},
        {"SimDetector: all, per frame (ms)", &with_sim.per_frame},
        {"UDepthDetector: perception (ms/frame)", &with_udepth.perception},
        {"UDepthDetector: planning (ms/cycle)", &with_udepth.planning},
        {"UDepthDetector: all, per frame (ms)", &with_udepth.per_frame}})
    std::fprintf(stderr, "%-44s %8.2f %8.2f %8.2f %8.2f %8zu\n", name, quantile(*v, 0.5),
                 quantile(*v, 0.9), quantile(*v, 0.99), quantile(*v, 1.0), v->size());
  std::fprintf(
      stderr,
      "(median perception + median planning) / %.1f ms frame period = %.3f (SimDetector), "
      "%.3f (UDepthDetector)\n"
      "SimDetector's perception excludes detection (the simulator reads the mask); "
      "UDepthDetector's includes it.\n"
      "paper: ~200 ms per planning cycle (i5-1145G7); goal: planning median <= 5 ms, p99 <= 20 ms, "
      "perception median <= 5 ms, ratio <= 0.3\nsim_time / wall_time = %.1f\n",
      period_ms, ratio(with_sim), ratio(with_udepth), sim_s / wall_s);
  if (p.has("json")) {
    auto block = [&](const Timings& t) {
      return nlohmann::json{{"perception_ms", summary(t.perception)},
                            {"planning_ms", summary(t.planning)},
                            {"look_around_ms", summary(t.look_around)},
                            {"per_frame_ms", summary(t.per_frame)},
                            {"frame_budget_ratio", ratio(t)}};
    };
    nlohmann::json out = block(with_sim);
    out["detection_timed"] = false;
    out["udepth"] = block(with_udepth);
    out["udepth"]["detection_timed"] = true;
    out["sim_speedup"] = sim_s / wall_s;
    std::cout << out.dump(2) << "\n";
  }
  return 0;
}

}  // namespace sf::app
