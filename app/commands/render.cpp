// `safeflight render`: what the UAV's camera sees at a given time, as files a
// person can open.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/png_io.hpp"
#include "planner_core/geometry/pose.hpp"
#include "server/agent/atomic_file.hpp"
#include "sim/world.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace sf::app {

namespace {

// Turbo-like false colour for depth: near red, far blue; invalid black.
std::array<std::uint8_t, 3> depthColor(std::uint16_t mm, double max_mm) {
  if (mm == 0) return {0, 0, 0};
  const double t = std::clamp(mm / max_mm, 0.0, 1.0);
  const double r = std::clamp(1.5 - std::abs(4.0 * t - 1.0), 0.0, 1.0);
  const double g = std::clamp(1.5 - std::abs(4.0 * t - 2.0), 0.0, 1.0);
  const double b = std::clamp(1.5 - std::abs(4.0 * t - 3.0), 0.0, 1.0);
  return {static_cast<std::uint8_t>(255 * r), static_cast<std::uint8_t>(255 * g),
          static_cast<std::uint8_t>(255 * b)};
}

std::array<std::uint8_t, 3> idColor(std::uint16_t id) {
  if (id == 0) return {0, 0, 0};
  const std::uint32_t h = id * 2654435761u;
  return {static_cast<std::uint8_t>(64 + (h >> 8) % 192),
          static_cast<std::uint8_t>(64 + (h >> 16) % 192),
          static_cast<std::uint8_t>(64 + (h >> 24) % 192)};
}

}  // namespace

int render(const Args& args) {
  cli::ArgParser p("safeflight render --scenario FILE --t SECONDS --out DIR [options]",
                   "Renders the UAV camera's view of a scenario at simulated time t and writes\n"
                   "depth.png (16-bit, millimetres, 0 = invalid), rgb.png, mask.png (16-bit\n"
                   "instance ids), depth_color.png and mask_color.png (false colour, for looking\n"
                   "at), and frame.json (intrinsics, poses, the id -> object table). People are\n"
                   "where their paths put them at t; the UAV is at its start pose unless --pose.");
  p.option("scenario", "FILE", "scenario JSON file")
      .option("t", "SECONDS", "simulated time", "0")
      .option("out", "DIR", "output folder (created if missing)")
      .option("seed", "N", "noise seed (default: the scenario's)", "")
      .option("pose", "X,Y,Z,YAW_DEG", "UAV position (m) and heading (degrees)", "")
      .flag("no-noise", "exact depth (no noise, no invalid pixels), and no pose noise");
  if (!p.parse(args, std::cout)) return 0;

  sim::Scenario scenario = sim::loadScenario(p.get("scenario"));
  const double t = p.getDouble("t");
  if (t < 0.0) throw cli::UsageError("--t must be >= 0");
  if (p.has("no-noise")) {
    scenario.depth_noise.enabled = false;
    scenario.pose_noise.position_sigma_m = 0.0;
  }
  const std::uint64_t seed =
      p.get("seed").empty() ? scenario.seed : static_cast<std::uint64_t>(p.getInt("seed"));
  sim::World world(scenario, seed);
  if (!p.get("pose").empty()) {
    const auto v = p.getDoubles("pose", 4);
    sim::QuadState s;
    s.position_m = Eigen::Vector3d(v[0], v[1], v[2]);
    s.yaw_rad = geometry::deg2rad(v[3]);
    world.setUav(s);
  }
  world.setTime(t);
  world.setFrameSequence(std::llround(t * scenario.camera.rate_hz));
  const sim::CameraCapture cap = world.captureFrame();

  const std::filesystem::path dir = p.get("out");
  std::filesystem::create_directories(dir);
  const auto& f = cap.frame;
  io::writePng((dir / "depth.png").string(), f.depth_mm);
  io::writePng((dir / "rgb.png").string(), f.rgb);
  io::writePng((dir / "mask.png").string(), cap.object_id);
  sensor::RgbImage depth_vis(f.depth_mm.width, f.depth_mm.height, 3), mask_vis(depth_vis);
  const double max_mm = scenario.camera.max_range_m * 1000.0;
  for (std::size_t i = 0; i < f.depth_mm.data.size(); ++i) {
    const auto dc = depthColor(f.depth_mm.data[i], max_mm);
    const auto mc = idColor(cap.object_id.data[i]);
    for (int c = 0; c < 3; ++c) {
      depth_vis.data[3 * i + c] = dc[c];
      mask_vis.data[3 * i + c] = mc[c];
    }
  }
  io::writePng((dir / "depth_color.png").string(), depth_vis);
  io::writePng((dir / "mask_color.png").string(), mask_vis);

  auto pose_json = [](const Eigen::Isometry3d& T) {
    nlohmann::json rows = nlohmann::json::array();
    for (int r = 0; r < 4; ++r)
      rows.push_back({T.matrix()(r, 0), T.matrix()(r, 1), T.matrix()(r, 2), T.matrix()(r, 3)});
    return rows;
  };
  nlohmann::json meta;
  meta["scenario"] = scenario.name;
  meta["t_s"] = t;
  meta["seed"] = seed;
  meta["sequence"] = f.sequence;
  meta["intrinsics"] = {{"width", f.intrinsics.width}, {"height", f.intrinsics.height},
                        {"fx", f.intrinsics.fx},       {"fy", f.intrinsics.fy},
                        {"cx", f.intrinsics.cx},       {"cy", f.intrinsics.cy}};
  meta["depth_unit_m"] = 0.001;
  meta["T_world_camera"] = pose_json(f.T_world_camera);
  meta["T_world_camera_true"] = pose_json(cap.T_world_camera_true);
  meta["valid_depth_fraction"] =
      static_cast<double>(std::count_if(f.depth_mm.data.begin(), f.depth_mm.data.end(),
                                        [](auto d) { return d != 0; })) /
      static_cast<double>(f.depth_mm.data.size());
  nlohmann::json objects = nlohmann::json::array();
  std::vector<std::size_t> pixels(world.objects().size(), 0);
  for (auto id : cap.object_id.data)
    if (id < pixels.size()) ++pixels[id];
  for (const auto& o : world.objects())
    objects.push_back({{"id", o.id},
                       {"name", o.name},
                       {"class", sim::to_string(o.cls)},
                       {"pixels", pixels[o.id]}});
  meta["objects"] = objects;
  server::writeFileAtomically(dir / "frame.json", meta.dump(2) + "\n");

  std::cerr << "rendered " << scenario.name << " at t=" << t << " s into " << dir.string() << " ("
            << f.intrinsics.width << "x" << f.intrinsics.height << ")\n";
  return 0;
}

}  // namespace sf::app
