// `safeflight bench tracking` (docs/benchmarks.md §1, paper Table 1): accuracy
// of the tracked pedestrian's position and velocity in the corridor, for the
// RGB path (SimDetector, standing in for NanoDet) and the depth-only path
// (UDepthDetector), the detection rate with the pedestrian 0.5 m from a wall,
// and the perception time per frame.
//
// The UAV flies a scripted lane (start -> 1.2 m to the side of the centreline ->
// goal) at 1 m/s, facing along the corridor, not the planner: every trial sees
// the same encounter, so the figures measure perception alone.

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/paths.hpp"
#include "bench/lane_reference.hpp"
#include "bench/progress.hpp"
#include "bench/stats.hpp"
#include "planner_core/perception/pipeline.hpp"
#include "planner_core/perception/sim_detector.hpp"
#include "sim/world.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace sf::app {

using namespace sf::bench;

namespace {

struct PathResult {
  std::string detector;
  double pos_sq = 0, vel_sq = 0;  ///< over tracked frames, in the vehicle's (odometry) frame
  double world_pos_sq = 0;        ///< the same against the world (the odometry's drift included)
  std::size_t in_view = 0;        ///< frames with the pedestrian in range and visible
  std::size_t frames = 0;         ///< of those, frames with a confirmed track within 1 m
  std::size_t near_wall_in_view = 0, near_wall_detected = 0;
  std::vector<double> perception_ms, detect_ms, lift_ms, track_ms, map_ms;
  double sim_s = 0;
};

using Path = vehicle::SimDetectorKind;

// Flies one trial; calls `per_frame(world, pipeline, capture)` after each frame.
template <typename F>
double flyTrial(const sim::Scenario& scenario, Path path, std::uint64_t seed,
                perception::PerceptionParams params, F&& per_frame) {
  sim::World world(scenario, seed);
  params.use_global_map = false;  // the global map runs off the flight loop; not timed here
  perception::PerceptionPipeline pipeline(params, vehicle::makeSimDetector(path, scenario, seed));
  const std::vector<perception::TruthClass> classes = vehicle::truthClasses(world);

  const Eigen::Vector3d start = scenario.start.position_m;
  const Eigen::Vector3d goal = scenario.goal_m.value_or(start + Eigen::Vector3d(10, 0, 0));
  const LaneReference lane(
      {start, start + Eigen::Vector3d(2.5, -1.2, 0), goal + Eigen::Vector3d(-2.5, -1.2, 0), goal},
      1.0);
  const double dt = 1.0 / scenario.camera.rate_hz;
  const int frames = static_cast<int>(lane.duration() / dt) + 30;
  sim::CameraCapture cap;
  for (int k = 0; k < frames; ++k) {
    world.step(lane.at((k + 1) * dt), dt);
    world.captureFrame(cap);
    vehicle::feedGroundTruth(pipeline.detector(), cap, classes);
    pipeline.process(cap.frame);
    per_frame(world, pipeline, cap);
  }
  return frames * dt;
}

// Whether person i is in the camera's sensing range and visible in the frame.
bool inView(const sim::World& world, const sim::CameraCapture& cap, std::size_t i, double range_m) {
  const Eigen::Vector2d cam = cap.T_world_camera_true.translation().head<2>();
  if ((world.people()[i].position_m - cam).norm() > range_m) return false;
  const std::uint16_t id = world.personObjectId(i);
  return std::count(cap.object_id.data.begin(), cap.object_id.data.end(), id) >= 300;
}

PathResult runPath(Path path, const sim::Scenario& corridor, const sim::Scenario& near_wall,
                   int trials, std::uint64_t seed0, const perception::PerceptionParams& params,
                   ProgressBar& bar, long& done) {
  PathResult r;
  r.detector = vehicle::to_string(path);
  for (int trial = 0; trial < trials; ++trial) {
    const std::uint64_t seed = seed0 + static_cast<std::uint64_t>(trial);
    r.sim_s += flyTrial(
        corridor, path, seed, params,
        [&](const sim::World& w, const perception::PerceptionPipeline& p,
            const sim::CameraCapture& cap) {
          const auto& tm = p.lastTimings();
          r.perception_ms.push_back(tm.total());
          r.detect_ms.push_back(tm.detect_ms);
          r.lift_ms.push_back(tm.lift_ms);
          r.track_ms.push_back(tm.track_ms);
          r.map_ms.push_back(tm.map_ms);
          if (!inView(w, cap, 0, corridor.camera.max_range_m)) return;
          ++r.in_view;
          // The truth where the vehicle's odometry puts it: the tracker's
          // job; against the world the odometry's drift is added.
          const sim::PersonState& person = w.people()[0];
          const auto& odo = w.odometry();
          const Eigen::Vector2d truth =
              odo.pointToOdometry({person.position_m.x(), person.position_m.y(), 0}).head<2>();
          const Eigen::Vector2d truth_v =
              odo.vectorToOdometry({person.velocity_mps.x(), person.velocity_mps.y(), 0}).head<2>();
          const perception::Track* best = nullptr;
          double best_d = 1.0;  // a track farther than 1 m is not this person's
          for (const auto& t : p.tracker().tracks()) {
            if (t.status != perception::TrackStatus::kConfirmed) continue;
            const double d = (t.positionAt(w.time()) - truth).norm();
            if (d < best_d) {
              best_d = d;
              best = &t;
            }
          }
          if (!best) return;
          r.pos_sq += (best->positionAt(w.time()) - truth).squaredNorm();
          r.vel_sq += (best->kf.velocity() - truth_v).squaredNorm();
          r.world_pos_sq += (best->positionAt(w.time()) - person.position_m).squaredNorm();
          ++r.frames;
        });
    bar.update(++done);
    // Near-wall detection rate: a lifted detection within 0.5 m of the person.
    r.sim_s +=
        flyTrial(near_wall, path, seed, params,
                 [&](const sim::World& w, const perception::PerceptionPipeline& p,
                     const sim::CameraCapture& cap) {
                   if (!inView(w, cap, 0, near_wall.camera.max_range_m)) return;
                   // A detector slower than the camera is counted per run.
                   if (const auto* d = dynamic_cast<const perception::SimDetector*>(&p.detector());
                       d && !d->deliversAt(cap.frame.sequence))
                     return;
                   ++r.near_wall_in_view;
                   // Detections may describe the previous frame: compare with the truth
                   // then.
                   for (const auto& o : p.lastObjects()) {
                     const double t_obs = o.stamp_s;
                     const Eigen::Vector2d truth = w.personPath(0).at(t_obs).position_m;
                     if ((o.centroid_world.head<2>() - truth).norm() < 0.5) {
                       ++r.near_wall_detected;
                       break;
                     }
                   }
                 });
    bar.update(++done);
  }
  return r;
}

}  // namespace

int trackingBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench tracking [options]",
      "Paper Table 1: RMSE of the tracked pedestrian's position and velocity in the\n"
      "corridor (frames with the pedestrian in range and its track confirmed), for the\n"
      "RGB path (SimDetector) and the depth-only path (UDepthDetector), with the\n"
      "frames in view, the share tracked and an RMSE that charges misses; detection\n"
      "rate with the pedestrian 0.5 m from the wall; perception time per frame.");
  p.option("scenario", "FILE", "corridor scenario", "scenarios/corridor.json")
      .option("near-wall", "FILE", "near-wall scenario", "scenarios/corridor_near_wall.json")
      .option("trials", "N", "trials per path (seeds seed .. seed+N-1)", "3")
      .option("seed", "N", "first seed", "1")
      .option("accel-sigma", "MPS2", "tracker: Kalman acceleration noise", "")
      .option("meas-sigma", "M", "tracker: Kalman measurement sigma (of the fixed filter)", "")
      .option("filter", "adaptive|fixed",
              "tracker: measurement sigma estimated from the innovations, or --meas-sigma", "")
      .option("confirm-sigma", "MPS", "tracker: velocity sigma needed to confirm a track", "")
      .option("detector", "KINDS", "comma-separated: sim, sim-realistic, udepth",
              "sim,sim-realistic,udepth")
      .flag("json", "print one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const int trials = static_cast<int>(p.getInt("trials"));
  if (trials < 1 || trials > 100) throw cli::UsageError("--trials must be in [1, 100]");
  const auto seed = static_cast<std::uint64_t>(p.getInt("seed"));
  const sim::Scenario corridor = sim::loadScenario(paths::resolve(p.get("scenario")));
  const sim::Scenario near_wall = sim::loadScenario(paths::resolve(p.get("near-wall")));

  perception::PerceptionParams params;
  if (!p.get("accel-sigma").empty())
    params.tracker.kf.accel_noise_mps2 = p.getDouble("accel-sigma");
  if (!p.get("meas-sigma").empty()) params.tracker.kf.meas_sigma_m = p.getDouble("meas-sigma");
  if (const std::string f = p.get("filter"); !f.empty()) {
    if (f != "adaptive" && f != "fixed")
      throw cli::UsageError("--filter must be adaptive or fixed, not '" + f + "'");
    params.tracker.kf.adaptive = f == "adaptive";
  }
  if (!p.get("confirm-sigma").empty())
    params.tracker.confirm_speed_sigma_mps = p.getDouble("confirm-sigma");

  std::vector<Path> paths;
  std::stringstream list(p.get("detector"));
  for (std::string item; std::getline(list, item, ',');) {
    const auto k = vehicle::simDetectorKindFromString(item);
    if (!k) throw cli::UsageError("--detector: '" + item + "' is not sim, sim-realistic or udepth");
    paths.push_back(*k);
  }
  if (paths.empty()) throw cli::UsageError("--detector names no detector");

  const auto wall0 = std::chrono::steady_clock::now();
  ProgressBar bar("tracking", 2L * trials * static_cast<long>(paths.size()));
  long done = 0;
  std::vector<PathResult> results;
  for (Path path : paths)
    results.push_back(runPath(path, corridor, near_wall, trials, seed, params, bar, done));
  bar.finish();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  double sim_s = 0;
  nlohmann::json methods = nlohmann::json::array();
  std::fprintf(stderr, "\n%-13s %8s %8s %14s %16s %15s %13s %15s %12s %10s\n", "detector",
               "in view", "tracked", "position RMSE", "velocity RMSE", "misses charged",
               "world frame", "near-wall det.", "perc. med", "perc. p99");
  for (const auto& r : results) {
    sim_s += r.sim_s;
    const double pos = rms(r.pos_sq, r.frames), vel = rms(r.vel_sq, r.frames);
    const double world_pos = rms(r.world_pos_sq, r.frames);
    // Every in-view frame without a track counts as the association gate's 1 m.
    const double charged = rms(r.pos_sq + double(r.in_view - r.frames) * 1.0, r.in_view);
    const double share = r.in_view ? double(r.frames) / double(r.in_view) : 0.0;
    const double rate =
        r.near_wall_in_view ? double(r.near_wall_detected) / double(r.near_wall_in_view) : 0.0;
    const double med = quantile(r.perception_ms, 0.5), p99 = quantile(r.perception_ms, 0.99);
    std::fprintf(stderr,
                 "%-13s %8zu %7.1f%% %12.3f m %12.3f m/s %13.3f m %11.3f m %14.1f%% %9.2f ms "
                 "%7.2f ms\n",
                 r.detector.c_str(), r.in_view, 100 * share, pos, vel, charged, world_pos,
                 100 * rate, med, p99);
    methods.push_back({{"detector", r.detector},
                       {"in_view_frames", r.in_view},
                       {"tracked_frames", r.frames},
                       {"tracked_share", share},
                       {"position_rmse_m", pos},
                       {"velocity_rmse_mps", vel},
                       {"position_rmse_misses_charged_m", charged},
                       {"position_rmse_world_frame_m", world_pos},
                       {"near_wall_detection_rate", rate},
                       {"near_wall_frames", r.near_wall_in_view},
                       {"perception_ms", {{"median", med}, {"p99", p99}}},
                       {"stage_median_ms",
                        {{"detect", quantile(r.detect_ms, 0.5)},
                         {"lift", quantile(r.lift_ms, 0.5)},
                         {"track", quantile(r.track_ms, 0.5)},
                         {"map", quantile(r.map_ms, 0.5)}}}});
    std::fprintf(stderr,
                 "              stages (median ms): detect %.2f, lift %.2f, track %.3f, map %.2f\n",
                 quantile(r.detect_ms, 0.5), quantile(r.lift_ms, 0.5), quantile(r.track_ms, 0.5),
                 quantile(r.map_ms, 0.5));
  }
  std::fprintf(stderr,
               "RMSE over tracked frames (a confirmed track within 1 m), as the paper reports it,\n"
               "against the truth in the vehicle's odometry frame; \"world frame\": against the\n"
               "world, the odometry's drift included; \"misses charged\": every in-view frame\n"
               "without a track counts as 1 m.\n"
               "paper: NanoDet+KF 0.14 m / 0.16 m/s, Method III (U-depth) 0.11 / 0.08; goal <= "
               "0.10 m / 0.07 m/s\n"
               "sim_time / wall_time = %.1f\n",
               sim_s / wall_s);
  if (p.has("json")) {
    nlohmann::json out = {{"methods", methods},
                          {"perception_ms",
                           {{"median", quantile(results[0].perception_ms, 0.5)},
                            {"p99", quantile(results[0].perception_ms, 0.99)}}},
                          {"sim_speedup", sim_s / wall_s},
                          {"trials", trials},
                          {"seed", seed}};
    std::cout << out.dump(2) << "\n";
  }
  return 0;
}

}  // namespace sf::app
