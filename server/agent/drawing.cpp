#include "server/agent/drawing.hpp"

#include <cmath>
#include <set>

namespace sf::server {

using nlohmann::json;

namespace {
double round3(double v) {
  return std::round(v * 1000.0) / 1000.0;
}
}  // namespace

json curveJson(const geometry::UniformBspline& curve) {
  if (curve.empty()) return nullptr;
  json cps = json::array();
  for (const auto& q : curve.controlPoints())
    cps.push_back({round3(q.x()), round3(q.y()), round3(q.z())});
  return {{"start_s", curve.startTime()},
          {"knot_interval_s", curve.knotInterval()},
          {"control_points", cps}};
}

json predictionsJson(const std::vector<planning::MovingObstacle>& obstacles) {
  json out = json::array();
  for (const auto& o : obstacles) {
    json hulls = json::array();
    for (const auto& h : o.segment_hulls) {
      json fp = json::array();
      for (const auto& p : h.footprint) fp.push_back({round3(p.x()), round3(p.y())});
      hulls.push_back({{"t0_s", h.t0_s}, {"t1_s", h.t1_s}, {"footprint", fp}});
    }
    out.push_back({{"track_id", o.track_id}, {"hulls", hulls}});
  }
  return out;
}

json pointsJson(const std::vector<Eigen::Vector2d>& points) {
  json out = json::array();
  for (const auto& p : points) out.push_back({round3(p.x()), round3(p.y())});
  return out;
}

json pointsJson(const std::vector<Eigen::Vector3d>& points) {
  json out = json::array();
  for (const auto& p : points) out.push_back({round3(p.x()), round3(p.y()), round3(p.z())});
  return out;
}

json occupiedCellsJson(const perception::LocalMap& map, double z_min_m, double z_max_m) {
  const double res = map.params().resolution_m;
  std::set<std::pair<long, long>> cells;
  for (const auto& v : map.occupiedVoxels()) {
    if (v.z() < z_min_m || v.z() > z_max_m) continue;
    cells.insert({std::lround(std::floor(v.x() / res)), std::lround(std::floor(v.y() / res))});
  }
  json list = json::array();
  for (const auto& [i, j] : cells)
    list.push_back({round3((static_cast<double>(i) + 0.5) * res),
                    round3((static_cast<double>(j) + 0.5) * res)});
  const auto lo = map.windowMin(), hi = map.windowMax();
  return {{"resolution_m", res},
          {"window", {{"min", {lo.x(), lo.y()}}, {"max", {hi.x(), hi.y()}}}},
          {"cells", list}};
}

}  // namespace sf::server
