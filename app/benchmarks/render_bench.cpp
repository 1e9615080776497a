// `safeflight bench render`: how fast the simulated RGB-D camera renders
// depth + RGB + instance mask, noise included, while the UAV flies the scenario.

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/paths.hpp"
#include "bench/progress.hpp"
#include "sim/world.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace sf::app {

using namespace sf::bench;

namespace {

struct SceneResult {
  std::string scenario;
  long frames = 0;
  double render_s = 0.0;
  double sim_s = 0.0;
  double wall_s = 0.0;
  double valid_fraction = 0.0;
  int width = 0, height = 0;
};

SceneResult runScene(const std::string& path, long frames, std::uint64_t seed_override,
                     bool have_seed) {
  sim::Scenario scenario = sim::loadScenario(path);
  const std::uint64_t seed = have_seed ? seed_override : scenario.seed;
  sim::World world(scenario, seed);
  const double dt = 1.0 / scenario.camera.rate_hz;
  // Fly toward the goal (or straight ahead) so the views change from frame to frame.
  const Eigen::Vector3d goal = scenario.goal_m.value_or(
      scenario.start.position_m +
      Eigen::Vector3d(std::cos(scenario.start.yaw_rad), std::sin(scenario.start.yaw_rad), 0) * 5.0);
  const auto sp = sim::Setpoint::hover(goal, scenario.start.yaw_rad);

  SceneResult r;
  r.scenario = scenario.name;
  r.frames = frames;
  r.width = scenario.camera.width_px;
  r.height = scenario.camera.height_px;
  sim::CameraCapture cap;
  ProgressBar bar("render " + scenario.name, frames);
  double valid = 0.0;
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  for (long k = 0; k < frames; ++k) {
    world.step(sp, dt);
    const auto t0 = Clock::now();
    world.captureFrame(cap);
    r.render_s += std::chrono::duration<double>(Clock::now() - t0).count();
    valid += static_cast<double>(std::count_if(cap.frame.depth_mm.data.begin(),
                                               cap.frame.depth_mm.data.end(),
                                               [](std::uint16_t d) { return d != 0; })) /
             static_cast<double>(cap.frame.depth_mm.data.size());
    bar.update(k + 1);
  }
  bar.finish();
  r.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  r.sim_s = frames * dt;
  r.valid_fraction = valid / static_cast<double>(frames);
  return r;
}

}  // namespace

int renderBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench render [options]",
      "Frames per second of the simulated RGB-D camera (depth with noise, RGB and\n"
      "instance mask) while the UAV flies toward the scenario's goal, single-threaded.\n"
      "The reported fps is the lowest over the scenarios.");
  p.option("scenario", "FILES", "comma-separated scenario files",
           "scenarios/corridor.json,scenarios/scene2.json")
      .option("frames", "N", "frames per scenario", "900")
      .option("seed", "N", "noise seed (default: each scenario's)", "")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const long frames = p.getInt("frames");
  if (frames < 1 || frames > 1000000) throw cli::UsageError("--frames must be in [1, 1000000]");
  const bool have_seed = !p.get("seed").empty();
  const std::uint64_t seed = have_seed ? static_cast<std::uint64_t>(p.getInt("seed")) : 0;

  std::vector<SceneResult> results;
  std::stringstream list(p.get("scenario"));
  for (std::string item; std::getline(list, item, ',');)
    results.push_back(runScene(paths::resolve(item), frames, seed, have_seed));

  if (results.empty()) throw cli::UsageError("--scenario names no file");
  double min_fps = 1e300, sim_s = 0.0, wall_s = 0.0;
  std::fprintf(stderr, "\n%-12s %8s %10s %12s %10s\n", "scenario", "frames", "fps", "ms/frame",
               "valid");
  nlohmann::json scenes = nlohmann::json::array();
  for (const auto& r : results) {
    const double fps = r.frames / r.render_s;
    min_fps = std::min(min_fps, fps);
    sim_s += r.sim_s;
    wall_s += r.wall_s;
    std::fprintf(stderr, "%-12s %8ld %10.1f %12.3f %9.1f%%\n", r.scenario.c_str(), r.frames, fps,
                 1000.0 * r.render_s / r.frames, 100.0 * r.valid_fraction);
    scenes.push_back({{"scenario", r.scenario},
                      {"frames", r.frames},
                      {"fps", fps},
                      {"ms_per_frame", 1000.0 * r.render_s / r.frames},
                      {"valid_depth_fraction", r.valid_fraction}});
  }
  std::fprintf(stderr, "goal >= 300 fps at 640x480; lowest %.1f fps; sim_time / wall_time = %.1f\n",
               min_fps, sim_s / wall_s);
  if (p.has("json")) {
    nlohmann::json out = {{"fps", min_fps},
                          {"width", results.front().width},
                          {"height", results.front().height},
                          {"scenarios", scenes},
                          {"sim_speedup", sim_s / wall_s}};
    std::cout << out.dump(2) << "\n";
  }
  return 0;
}

}  // namespace sf::app
