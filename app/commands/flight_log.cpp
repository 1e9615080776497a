// The per-frame flight log (flight_log.hpp).

#include "app/commands/flight_log.hpp"

#include "server/agent/drawing.hpp"

#include <cstdio>

namespace sf::app {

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

}  // namespace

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

nlohmann::json flightLogHeader(const sim::Scenario& scenario, std::uint64_t seed,
                               const std::string& planner, const std::string& detector,
                               const std::optional<Eigen::Vector3d>& goal_m) {
  nlohmann::json statics = nlohmann::json::array();
  for (const auto& s : scenario.statics)
    statics.push_back({{"name", s.name},
                       {"kind", sim::to_string(s.cls)},
                       {"min", vec(s.box.min)},
                       {"max", vec(s.box.max)}});
  return nlohmann::json{
      {"format", "safeflight-flight-log/1"},
      {"scenario", scenario.name},
      {"seed", seed},
      {"planner", planner},
      {"detector", detector},
      {"goal", goal_m ? vec(*goal_m) : nlohmann::json(nullptr)},
      {"geofence", {{"min", vec(scenario.geofence.min)}, {"max", vec(scenario.geofence.max)}}},
      {"static", statics},
      {"camera",
       {{"hfov_deg", scenario.camera.hfov_deg}, {"max_range_m", scenario.camera.max_range_m}}}};
}

nlohmann::json flightLogFrame(const sim::World& world, const autopilot::Autopilot& pilot,
                              const std::vector<autopilot::Event>& events, long frame_index) {
  nlohmann::json frame;
  frame["t"] = world.time();
  frame["uav"] = {{"p", vec(world.uav().position_m)},
                  {"v", vec(world.uav().velocity_mps)},
                  {"yaw", world.uav().yaw_rad}};
  frame["mode"] = autopilot::to_string(pilot.mode());
  nlohmann::json people = nlohmann::json::array();
  for (std::size_t i = 0; i < world.people().size(); ++i)
    people.push_back({{"name", world.scenario().people[i].name},
                      {"p", vec(world.people()[i].position_m)},
                      {"v", vec(world.people()[i].velocity_mps)}});
  frame["people"] = people;
  nlohmann::json tracks = nlohmann::json::array();
  for (const auto& t : pilot.perception().tracker().tracks()) {
    tracks.push_back({{"id", t.id},
                      {"status", perception::to_string(t.status)},
                      {"motion", perception::to_string(t.motion)},
                      {"p", vec(t.positionAt(world.time()))},
                      {"v", vec(t.kf.velocity())},
                      {"width", t.width_m},
                      {"height", t.height_m}});
    // Mostly lifted through structure: a pillar or a wall taken for a person.
    if (t.mostlyThroughStructure()) tracks.back()["structure"] = true;
  }
  frame["tracks"] = tracks;
  if (!pilot.trajectory().empty()) frame["trajectory"] = curve(pilot.trajectory());
  if (pilot.lastTimings().planned && pilot.lastPlan().status != planning::PlanStatus::kNoPath)
    frame["search"] = curve(pilot.lastPlan().search_trajectory);
  if (!pilot.lastObstacles().empty())
    frame["predictions"] = server::predictionsJson(pilot.lastObstacles());
  if (pilot.route()) frame["route"] = server::pointsJson(pilot.route().points);
  if (const auto points = pilot.wayOut(world.time()); !points.empty()) {
    std::vector<Eigen::Vector3d> way_out;
    for (const auto& q : points) way_out.push_back(q.p);
    frame["way_out"] = server::pointsJson(way_out);
  }
  if (frame_index % 15 == 0) {  // the static map and possible unseen people twice a second
    frame["map"] = server::occupiedCellsJson(pilot.perception().localMap());
    if (!pilot.phantoms().empty()) frame["unseen"] = server::pointsJson(pilot.phantoms().sources());
    if (!pilot.unseenReach().empty())
      frame["unseen_reach"] = server::pointsJson(pilot.unseenReach().possibleCells());
  }
  // People lost from view who may have turned back: where on their line.
  nlohmann::json back = nlohmann::json::array();
  const auto& tb = pilot.turnedBack();
  for (const auto& w : tb.people())
    for (const auto& [b1, b2] : w.alive) {
      const auto [a1, a2] = w.extent(b1, b2, world.time());
      if (a1 > a2) continue;
      const Eigen::Vector2d p = w.p0 + w.u * a1, q = w.p0 + w.u * a2;
      back.push_back({{"track", w.track_id},
                      {"from", {p.x(), p.y()}},
                      {"to", {q.x(), q.y()}},
                      {"half_width", w.half_width_m + w.lateral(world.time(), tb.params())}});
    }
  if (!back.empty()) frame["turned_back"] = back;
  if (!pilot.lastRefusal().empty()) frame["refusal"] = pilot.lastRefusal();
  frame["clearance_m"] = world.clearance().to_people_m;
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& e : events)
    ev.push_back(
        {{"type", autopilot::to_string(e.type)}, {"track", e.track_id}, {"text", describe(e)}});
  frame["events"] = ev;
  return frame;
}

}  // namespace sf::app
