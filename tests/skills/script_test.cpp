// Scripts: every kind of error is reported with its path, all of them at once;
// repeat blocks expand within their limits; the dry run checks vehicle state,
// the geofence for relative moves, result names and the expected duration.

#include "skills/script.hpp"

#include "test_world.hpp"

#include <gtest/gtest.h>

namespace sf::skills {
namespace {

using nlohmann::json;

using testing::corridor;

VehicleSnapshot landed() {
  VehicleSnapshot v;
  v.position_m = {0.5, 0, 0};
  v.home_m = {0.5, 0, 0};
  return v;
}

ValidationResult check(const std::string& text, const VehicleSnapshot& v = landed(),
                       const ScriptLimits& limits = {}) {
  return validateScriptText(text, corridor(), v, limits);
}

bool hasProblem(const ValidationResult& r, const std::string& path, const std::string& words = "") {
  for (const auto& p : r.problems)
    if (p.path == path && p.message.find(words) != std::string::npos) return true;
  return false;
}

TEST(Script, TheContractsExampleIsValidAndExpands) {
  WorldInfo w = corridor();
  w.geofence = {{0, -5, 0}, {20, 5, 3}};  // Scene II's hall: room for the moves left
  w.landmarks.push_back({"behind_wall", {18, 0, 1.5}, ""});
  const auto r = validateScriptText(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 1.5},
      {"skill": "goto", "landmark": "behind_wall"},
      {"skill": "scan", "sweep_deg": 360},
      {"skill": "count", "class": "person", "as": "people"},
      {"skill": "report", "text": "I see {people} people behind the wall."},
      {"repeat": 2, "steps": [{"skill": "move", "direction": "left", "distance_m": 1}]},
      {"skill": "return_home"}]})",
                                    w, landed());
  ASSERT_TRUE(r.ok()) << toString(r.problems);
  ASSERT_EQ(r.steps.size(), 8u);
  EXPECT_EQ(r.steps[5].skill, "move");
  EXPECT_EQ(r.steps[6].path, "/steps/5/steps/0");
  EXPECT_GT(r.expected_duration_s, 10.0);
  EXPECT_LT(r.expected_duration_s, 120.0);
}

TEST(Script, MalformedAndWrongShapes) {
  EXPECT_TRUE(hasProblem(check("{not json"), "", "not valid JSON"));
  EXPECT_TRUE(hasProblem(check("[1, 2]"), "", "JSON object"));
  EXPECT_TRUE(hasProblem(check(R"({"steps": []})"), "/version"));
  EXPECT_TRUE(hasProblem(check(R"({"version": 2, "steps": [{"skill": "land"}]})"), "/version"));
  EXPECT_TRUE(hasProblem(check(R"({"version": 1})"), "/steps", "required"));
  EXPECT_TRUE(hasProblem(check(R"({"version": 1, "steps": {}})"), "/steps", "list"));
  EXPECT_TRUE(hasProblem(check(R"({"version": 1, "steps": []})"), "/steps", "empty"));
  EXPECT_TRUE(
      hasProblem(check(R"({"version": 1, "steps": [{"skill": "land"}], "extra": 1})"), "/extra"));
  ScriptLimits tiny;
  tiny.max_bytes = 10;
  EXPECT_TRUE(hasProblem(check(R"({"version": 1, "steps": [{"skill": "land"}]})", landed(), tiny),
                         "", "bytes"));
}

TEST(Script, ReportsEveryProblemWithItsPath) {
  const auto r = check(R"({"version": 1, "steps": [
      {"skill": "takeoff", "altitude_m": 12},
      {"skill": "fly_to_mars"},
      {"skill": "goto", "landmark": "end_of_corridor", "colour": "red"},
      {"skill": "move", "direction": "up", "distance_m": "far"}]})");
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.steps.empty());
  EXPECT_TRUE(hasProblem(r, "/steps/0/altitude_m", "altitude limit"));
  EXPECT_TRUE(hasProblem(r, "/steps/1/skill", "unknown skill"));
  EXPECT_TRUE(hasProblem(r, "/steps/2/colour", "unknown field"));
  EXPECT_TRUE(hasProblem(r, "/steps/3/distance_m", "number"));
  EXPECT_EQ(r.problems.size(), 4u) << toString(r.problems);
}

TEST(Script, RepeatBlocksAreBounded) {
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"repeat": 21, "steps": [{"skill": "report", "text": "x"}]}]})"),
      "/steps/0/repeat"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"repeat": 0, "steps": [{"skill": "report", "text": "x"}]}]})"),
      "/steps/0/repeat"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"repeat": 2.5, "steps": [{"skill": "report", "text": "x"}]}]})"),
      "/steps/0/repeat"));
  EXPECT_TRUE(hasProblem(check(R"({"version": 1, "steps": [{"repeat": 2}]})"), "/steps/0/steps"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"repeat": 2, "steps": [{"skill": "report", "text": "x"}], "times": 3}]})"),
      "/steps/0/times"));
  // Nesting: depth 3 is allowed, 4 is not.
  const std::string leaf = R"({"skill": "report", "text": "x"})";
  auto nest = [&](int depth) {
    std::string s = leaf;
    for (int i = 0; i < depth; ++i) s = R"({"repeat": 2, "steps": [)" + s + "]}";
    return R"({"version": 1, "steps": [)" + s + "]}";
  };
  EXPECT_TRUE(check(nest(3)).ok()) << toString(check(nest(3)).problems);
  EXPECT_EQ(check(nest(3)).steps.size(), 8u);
  EXPECT_TRUE(hasProblem(check(nest(4)), "/steps/0/steps/0/steps/0/steps/0", "nest"));
  // 20 × 20 = 400 steps after expansion: over the 200 limit.
  const std::string big =
      R"({"version": 1, "steps": [{"repeat": 20, "steps": [{"repeat": 20, "steps": [)" + leaf +
      "]}]}]}";
  EXPECT_TRUE(hasProblem(check(big), "/steps", "200"));
  // A problem inside a repeated body is reported once, at the body's path.
  const auto r = check(
      R"({"version": 1, "steps": [{"repeat": 3, "steps": [{"skill": "hover", "duration_s": -1}]}]})");
  EXPECT_EQ(r.problems.size(), 1u);
  EXPECT_TRUE(hasProblem(r, "/steps/0/steps/0/duration_s"));
}

TEST(Script, VehicleStateRules) {
  EXPECT_TRUE(
      hasProblem(check(R"({"version": 1, "steps": [{"skill": "goto", "landmark": "start"}]})"),
                 "/steps/0", "take off first"));
  EXPECT_TRUE(
      hasProblem(check(R"({"version": 1, "steps": [{"skill": "takeoff"}, {"skill": "takeoff"}]})"),
                 "/steps/1", "already flying"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"skill": "takeoff"}, {"skill": "land"}, {"skill": "hover"}]})"),
      "/steps/2", "take off first"));
  VehicleSnapshot flying = landed();
  flying.flying = true;
  flying.position_m.z() = 1.2;
  EXPECT_TRUE(check(R"({"version": 1, "steps": [{"skill": "land"}]})", flying).ok());
  EXPECT_TRUE(hasProblem(check(R"({"version": 1, "steps": [{"skill": "takeoff"}]})", flying),
                         "/steps/0", "already flying"));
  // detect, count and report need no flight.
  EXPECT_TRUE(
      check(
          R"({"version": 1, "steps": [{"skill": "count", "as": "n"}, {"skill": "report", "text": "{n}"}]})")
          .ok());
}

TEST(Script, TheGeofenceIsCheckedForEveryTargetBeforeAnythingMoves) {
  VehicleSnapshot flying = landed();
  flying.flying = true;
  flying.position_m.z() = 1.2;
  EXPECT_TRUE(hasProblem(
      check(R"({"version": 1, "steps": [{"skill": "goto", "x_m": 20, "y_m": 0}]})", flying),
      "/steps/0", "geofence"));
  // Relative moves are dry-run from the vehicle's pose: 4 m left of y = 0 leaves the 2 m corridor.
  EXPECT_TRUE(hasProblem(
      check(R"({"version": 1, "steps": [{"skill": "move", "direction": "left", "distance_m": 4}]})",
            flying),
      "/steps/0", "geofence"));
  // Three 0.6 m moves left: the third crosses the margin (y 1.8 > 1.7).
  const auto r = check(
      R"({"version": 1, "steps": [{"repeat": 3, "steps": [{"skill": "move", "direction": "left", "distance_m": 0.6}]}]})",
      flying);
  EXPECT_TRUE(hasProblem(r, "/steps/0/steps/0", "geofence")) << toString(r.problems);
  EXPECT_TRUE(hasProblem(
      check(R"({"version": 1, "steps": [{"skill": "move", "direction": "up", "distance_m": 2}]})",
            flying),
      "/steps/0", "altitude"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"skill": "fly_path", "waypoints": [{"x_m": 3, "y_m": 0}, {"x_m": 3, "y_m": 5}]}]})",
          flying),
      "/steps/0/waypoints/1", "geofence"));
  // The landing: takeoff, then moves, then a turn changes where "forward" is.
  EXPECT_TRUE(
      check(R"({"version": 1, "steps": [{"skill": "takeoff"}, {"skill": "turn", "yaw_deg": 90},
      {"skill": "move", "direction": "forward", "distance_m": 1.5}]})")
          .ok());
  EXPECT_FALSE(
      check(R"({"version": 1, "steps": [{"skill": "takeoff"}, {"skill": "turn", "yaw_deg": 90},
      {"skill": "move", "direction": "forward", "distance_m": 2}]})")
          .ok());
}

TEST(Script, ResultNamesMustBeStoredBeforeTheyAreReported) {
  EXPECT_TRUE(hasProblem(
      check(R"({"version": 1, "steps": [{"skill": "report", "text": "I see {people}"}]})"),
      "/steps/0/text", "{people}"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"skill": "report", "text": "{n}"}, {"skill": "count", "as": "n"}]})"),
      "/steps/0/text"));
  EXPECT_TRUE(hasProblem(
      check(
          R"({"version": 1, "steps": [{"skill": "count", "as": "n"}, {"skill": "report", "text": "{n.colour}"}]})"),
      "/steps/1/text", "not a result reference"));
  EXPECT_TRUE(
      check(
          R"({"version": 1, "steps": [{"skill": "detect", "as": "n"}, {"skill": "report", "text": "{n.count} at {n.positions}"}]})")
          .ok());
}

TEST(Script, ExpectedDurationIsBounded) {
  const auto r = check(
      R"({"version": 1, "steps": [{"skill": "takeoff"}, {"repeat": 5, "steps": [{"skill": "hover", "duration_s": 200}]}]})");
  EXPECT_TRUE(hasProblem(r, "/steps", "limit is 900"));
}

TEST(Script, ReferencedNames) {
  EXPECT_EQ(referencedNames("a {x} b {y.count} {z.positions}"),
            (std::vector<std::string>{"x", "y", "z"}));
}

}  // namespace
}  // namespace sf::skills
