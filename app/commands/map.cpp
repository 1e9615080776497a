// `safeflight map`: flies a scenario with the perception pipeline and writes the
// global OctoMap (.bt, for octovis) and the local map's occupied voxels.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/detector_option.hpp"
#include "app/paths.hpp"
#include "app/png_io.hpp"
#include "bench/lane_reference.hpp"
#include "bench/progress.hpp"
#include "planner_core/perception/pipeline.hpp"
#include "planner_core/perception/sim_detector.hpp"
#include "server/agent/atomic_file.hpp"
#include "sim/world.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <fstream>
#include <iostream>

namespace sf::app {

using namespace sf::bench;

int map(const Args& args) {
  cli::ArgParser p(
      "safeflight map --scenario FILE --out FILE.bt [options]",
      "Flies the scenario (for now a scripted lane beside the start-goal line, at\n"
      "1 m/s) with the full perception pipeline and SimDetector, and writes the global\n"
      "OctoMap as a .bt file. People are kept out of it. Prints map statistics.");
  p.option("scenario", "FILE", "scenario JSON file")
      .option("out", "FILE", "OctoMap binary file to write (.bt)")
      .option("seed", "N", "seed", "1")
      .option("detector", "KIND", kDetectorHelp, "sim")
      .option("offset", "M", "lane offset to the right of the start-goal line", "1.2")
      .option("topdown", "FILE.png",
              "also write a top-down picture: map black, true walls grey, people red", "");
  if (!p.parse(args, std::cout)) return 0;
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  const auto seed = static_cast<std::uint64_t>(p.getInt("seed"));
  server::AtomicFile out(p.get("out"), std::ios::binary);  // named when whole

  sim::World world(scenario, seed);
  // The detector, with the noise every flight of that kind has.
  perception::PerceptionPipeline pipeline(
      perception::PerceptionParams{}, vehicle::makeSimDetector(detectorOption(p), scenario, seed));
  const std::vector<perception::TruthClass> classes = vehicle::truthClasses(world);

  const Eigen::Vector3d start = scenario.start.position_m;
  const Eigen::Vector3d goal = scenario.goal_m.value_or(start + Eigen::Vector3d(10, 0, 0));
  const auto lane = LaneReference::sideLane(start, goal, p.getDouble("offset"), 1.0);
  const double dt = 1.0 / scenario.camera.rate_hz;
  const int frames = static_cast<int>(lane.duration() / dt) + 30;
  ProgressBar bar("map " + scenario.name, frames);
  sim::CameraCapture cap;
  for (int k = 0; k < frames; ++k) {
    world.step(lane.at((k + 1) * dt), dt);
    world.captureFrame(cap);
    vehicle::feedGroundTruth(pipeline.detector(), cap, classes);
    pipeline.process(cap.frame);
    bar.update(k + 1);
  }
  bar.finish();
  perception::GlobalMap& global = *pipeline.globalMap();
  global.flush();
  if (!global.writeBinary(out.stream()))
    throw std::runtime_error("cannot write the OctoMap to " + p.get("out"));
  out.commit();
  if (!p.get("topdown").empty()) {
    // 0.05 m per pixel over the floor; a cell is black when the map has an
    // occupied voxel between 0.3 and 1.8 m above it.
    const double px = 0.05;
    const geometry::Aabb& f = scenario.floor;
    const int W = static_cast<int>((f.max.x() - f.min.x()) / px),
              H = static_cast<int>((f.max.y() - f.min.y()) / px);
    sensor::RgbImage img(W, H, 3, 255);
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const Eigen::Vector3d c(f.min.x() + (u + 0.5) * px, f.max.y() - (v + 0.5) * px, 0);
        std::array<std::uint8_t, 3> rgb = {255, 255, 255};
        for (const auto& o : scenario.statics)
          if (c.x() >= o.box.min.x() && c.x() <= o.box.max.x() && c.y() >= o.box.min.y() &&
              c.y() <= o.box.max.y())
            rgb = {200, 200, 200};
        for (double z = 0.35; z < 1.8; z += 0.1)
          if (global.isOccupied({c.x(), c.y(), z})) rgb = {0, 0, 0};
        for (const auto& person : world.people())
          if (geometry::distance(person.body, Eigen::Vector3d(c.x(), c.y(), 1.0)) == 0.0)
            rgb = {220, 30, 30};
        for (int ch = 0; ch < 3; ++ch) img.at(u, v, ch) = rgb[ch];
      }
    io::writePng(p.get("topdown"), img);
  }
  const auto stats = global.stats();
  std::cerr << "wrote " << p.get("out") << ": " << stats.occupied_leaves << " occupied leaves from "
            << stats.clouds_inserted << " clouds (" << stats.clouds_dropped
            << " dropped while the worker was busy); "
            << pipeline.localMap().occupiedVoxels().size()
            << " occupied voxels in the local window\n";
  return 0;
}

}  // namespace sf::app
