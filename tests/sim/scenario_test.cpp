#include "sim/scenario.hpp"
#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

namespace sf::sim {
namespace {

const std::string kDir = std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/";

// A small valid scenario; tests break one thing in it at a time.
std::string minimal(const std::string& extra_people = "",
                    const std::string& uav = R"("uav": {"start_m": [1, 0, 1]})") {
  return R"({"format": "safeflight-scenario/1", "name": "t",
             "geofence": {"min": [0, -2, 0], "max": [10, 2, 3]},
             "static": [{"name": "w", "kind": "wall", "min": [0, 2, 0], "max": [10, 2.2, 3]}],
             "people": [)" +
         extra_people + R"(], )" + uav + "}";
}

ScenarioError errorOf(const std::string& text) {
  try {
    parseScenario(text, "test.json");
  } catch (const ScenarioError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for: " << text;
  return ScenarioError("", "", "");
}

TEST(Scenario, CorridorIsThePapersCorridor) {
  const Scenario s = loadScenario(kDir + "corridor.json");
  EXPECT_EQ(s.name, "corridor");
  // 15 m x 4 m, walls 3 m high.
  EXPECT_DOUBLE_EQ(s.geofence.min.x(), 0.0);
  EXPECT_DOUBLE_EQ(s.geofence.max.x(), 15.0);
  EXPECT_DOUBLE_EQ(s.geofence.min.y(), -2.0);
  EXPECT_DOUBLE_EQ(s.geofence.max.y(), 2.0);
  for (const auto& w : s.statics) {
    EXPECT_EQ(w.cls, ObjectClass::kWall);
    EXPECT_DOUBLE_EQ(w.box.max.z(), 3.0);
  }
  ASSERT_EQ(s.people.size(), 1u);
  const PersonSpec& p = s.people[0];
  EXPECT_DOUBLE_EQ(p.speed_mps, 1.0);
  EXPECT_EQ(p.mode, PathMode::kBackAndForth);
  EXPECT_EQ(p.waypoints_m.front(), Eigen::Vector2d(12, 0));  // starts at x = 12 ...
  EXPECT_EQ(p.waypoints_m.back(), Eigen::Vector2d(3, 0));    // ... walking toward the UAV
  EXPECT_EQ(s.start.position_m, Eigen::Vector3d(0.5, 0, 1.2));
  ASSERT_TRUE(s.goal_m.has_value());
  EXPECT_EQ(*s.goal_m, Eigen::Vector3d(14.5, 0, 1.2));
  ASSERT_NE(s.findLandmark("end_of_corridor"), nullptr);
  EXPECT_EQ(s.findLandmark("nowhere"), nullptr);
}

TEST(Scenario, DefaultsAreTheCommonSettings) {
  const Scenario s = loadScenario(kDir + "corridor.json");
  EXPECT_EQ(s.camera.width_px, 640);
  EXPECT_EQ(s.camera.height_px, 480);
  EXPECT_DOUBLE_EQ(s.camera.hfov_deg, 87.0);
  EXPECT_DOUBLE_EQ(s.camera.vfov_deg, 58.0);
  EXPECT_DOUBLE_EQ(s.camera.rate_hz, 30.0);
  EXPECT_DOUBLE_EQ(s.camera.max_range_m, 6.0);
  EXPECT_DOUBLE_EQ(s.depth_noise.sigma_coeff_per_m, 0.0042);
  EXPECT_DOUBLE_EQ(s.depth_noise.invalid_fraction, 0.01);
  EXPECT_DOUBLE_EQ(s.detector_noise.edge_jitter_px, 3.0);
  EXPECT_DOUBLE_EQ(s.detector_noise.miss_rate, 0.05);
  EXPECT_DOUBLE_EQ(s.detector_noise.false_positives_per_frame, 0.02);
  EXPECT_EQ(s.detector_noise.latency_frames, 1);
  EXPECT_DOUBLE_EQ(s.pose_noise.position_sigma_m, 0.01);
  EXPECT_DOUBLE_EQ(s.vehicle.radius_m, 0.2);
  EXPECT_DOUBLE_EQ(s.vehicle.max_speed_mps, 1.5);
  EXPECT_DOUBLE_EQ(s.vehicle.max_accel_mps2, 3.0);
  EXPECT_FALSE(s.body.has_value());  // bodies drawn per person from body_ranges
  EXPECT_DOUBLE_EQ(s.body_ranges.width_min_m, 0.42);
  EXPECT_DOUBLE_EQ(s.body_ranges.height_max_m, 1.95);
}

TEST(Scenario, BodiesComeFromThePersonTheSceneOrTheSeed) {
  std::string text = minimal(R"(
      {"name": "a", "speed_mps": 1, "waypoints": [[1, 0], [2, 0]]},
      {"name": "b", "speed_mps": 1, "waypoints": [[1, 0], [2, 0]]},
      {"name": "c", "speed_mps": 1, "waypoints": [[1, 0], [2, 0]],
       "body": {"width_m": 0.7, "depth_m": 0.4, "height_m": 1.2}})");
  text.insert(text.size() - 1, R"(,
      "body_ranges": {"width_m": [0.4, 0.6], "depth_m": [0.2, 0.3], "height_m": [1.5, 2.0]})");
  const Scenario s = parseScenario(text, "x.json");
  const World w1(s, 1), w1again(s, 1), w2(s, 2);
  std::vector<double> widths;
  for (const World* w : {&w1, &w2})
    for (std::size_t i = 0; i < 2; ++i) {
      const PersonState st = w->personPath(i).at(0.0);
      EXPECT_GE(st.body.width_m, 0.4);
      EXPECT_LE(st.body.width_m, 0.6);
      EXPECT_GE(st.body.length_m, 0.2);
      EXPECT_LE(st.body.length_m, 0.3);
      EXPECT_GE(st.body.z_max_m, 1.5);
      EXPECT_LE(st.body.z_max_m, 2.0);
      widths.push_back(st.body.width_m);
    }
  // Drawn per person and per seed, the same for the same seed.
  EXPECT_NE(widths[0], widths[1]);
  EXPECT_NE(widths[0], widths[2]);
  EXPECT_EQ(w1.personPath(0).at(0.0).body.width_m, w1again.personPath(0).at(0.0).body.width_m);
  // A person's own body wins.
  EXPECT_DOUBLE_EQ(w1.personPath(2).at(0.0).body.width_m, 0.7);
  EXPECT_DOUBLE_EQ(w1.personPath(2).at(0.0).body.z_max_m, 1.2);
  // The scene's body, when given, is everyone's without their own.
  text.insert(text.size() - 1, R"(, "body": {"width_m": 0.45, "depth_m": 0.25, "height_m": 1.6})");
  const World fixed(parseScenario(text, "x.json"), 3);
  EXPECT_DOUBLE_EQ(fixed.personPath(0).at(0.0).body.width_m, 0.45);
  EXPECT_DOUBLE_EQ(fixed.personPath(1).at(0.0).body.width_m, 0.45);
  EXPECT_DOUBLE_EQ(fixed.personPath(2).at(0.0).body.width_m, 0.7);
  // A reversed range is refused with its field.
  std::string bad = minimal();
  bad.insert(bad.size() - 1, R"(, "body_ranges": {"width_m": [0.6, 0.4]})");
  try {
    (void)parseScenario(bad, "x.json");
    ADD_FAILURE() << "accepted a reversed range";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.field(), "/body_ranges/width_m");
  }
}

TEST(Scenario, FileOverridesDefaults) {
  std::string text = minimal();
  text.insert(text.size() - 1, R"(, "camera": {"width_px": 320, "max_range_m": 4.5},
                                  "depth_noise": {"enabled": false})");
  const Scenario s = parseScenario(text, "x.json");
  EXPECT_EQ(s.camera.width_px, 320);
  EXPECT_EQ(s.camera.height_px, 480);  // untouched
  EXPECT_DOUBLE_EQ(s.camera.max_range_m, 4.5);
  EXPECT_FALSE(s.depth_noise.enabled);
}

TEST(Scenario, ScenesMatchTheBenchmarks) {
  const Scenario s1 = loadScenario(kDir + "scene1.json");
  const Scenario s2 = loadScenario(kDir + "scene2.json");
  int pillars = 0;
  for (const auto& o : s1.statics)
    if (o.cls == ObjectClass::kPillar) {
      ++pillars;
      EXPECT_NEAR(o.box.size().x(), 0.6, 1e-9);
      EXPECT_NEAR(o.box.size().y(), 0.6, 1e-9);
    }
  EXPECT_EQ(pillars, 6);
  EXPECT_NEAR(s1.geofence.size().x(), 20.0, 1e-9);
  EXPECT_NEAR(s1.geofence.size().y(), 10.0, 1e-9);
  EXPECT_NEAR((*s1.goal_m - s1.start.position_m).norm(), 18.0, 1e-9);
  ASSERT_EQ(s1.people.size(), 1u);
  EXPECT_DOUBLE_EQ(s1.people[0].speed_mps, 1.2);

  ASSERT_EQ(s2.people.size(), 4u);
  for (const auto& p : s2.people) {
    EXPECT_GE(p.speed_mps, 0.8);
    EXPECT_LE(p.speed_mps, 1.5);
  }
  // The 4 m wall stands between start and goal.
  const StaticObject* wall = nullptr;
  for (const auto& o : s2.statics)
    if (o.name == "wall_before_goal") wall = &o;
  ASSERT_NE(wall, nullptr);
  EXPECT_NEAR(wall->box.size().y(), 4.0, 1e-9);
  EXPECT_GT(s2.goal_m->x(), wall->box.max.x());
  EXPECT_LT(s2.start.position_m.x(), wall->box.min.x());
  EXPECT_NE(s2.findLandmark("behind_wall"), nullptr);
}

TEST(Scenario, MalformedJsonNamesTheFile) {
  const auto e = errorOf(R"({"format": )");
  EXPECT_EQ(e.file(), "test.json");
  EXPECT_NE(e.problem().find("malformed JSON"), std::string::npos);
}

TEST(Scenario, ErrorsNameFieldAndProblem) {
  struct Case {
    std::string text, field, problem_part;
  };
  const std::string walker = R"({"name": "a", "speed_mps": 1, "waypoints": [[1, 0], [5, 0]]})";
  const std::vector<Case> cases = {
      {R"({"name": "t"})", "/format", "missing"},
      {minimal(R"({"name": "a", "speed_mps": "fast", "waypoints": [[1,0],[2,0]]})"),
       "/people/0/speed_mps", "expected a number"},
      {minimal(R"({"name": "a", "speed_mps": -1, "waypoints": [[1,0],[2,0]]})"),
       "/people/0/speed_mps", "outside"},
      {minimal(R"({"name": "a", "speed_mps": 1, "waypoints": [[1,0]]})"), "/people/0/waypoints",
       "at least 2"},
      {minimal(R"({"name": "a", "speed_mps": 1, "waypoints": [[1,0],[1,0]]})"),
       "/people/0/waypoints/1", "repeats"},
      {minimal(R"({"name": "a", "speed_mps": 1, "waypoints": [[1,0,3],[2,0]]})"),
       "/people/0/waypoints/0", "array of 2"},
      {minimal(R"({"name": "a", "speed_mps": 1, "path": "zigzag", "waypoints": [[1,0],[2,0]]})"),
       "/people/0/path", "not a path mode"},
      {minimal(R"({"name": "a", "speeed_mps": 1, "speed_mps": 1, "waypoints": [[1,0],[2,0]]})"),
       "/people/0/speeed_mps", "unknown field"},
      {minimal(walker + "," + walker), "/people/1/name", "duplicate"},
      {minimal("", R"("uav": {"start_m": [50, 0, 1]})"), "/uav/start_m", "outside the geofence"},
      {minimal("", R"("uav": {})"), "/uav/start_m", "missing"},
      {minimal("", R"("uav": {"start_m": [1, 0, 1], "goal_m": [1, 0]})"), "/uav/goal_m",
       "array of 3"},
  };
  for (const auto& c : cases) {
    const auto e = errorOf(c.text);
    EXPECT_EQ(e.file(), "test.json");
    EXPECT_EQ(e.field(), c.field) << e.what();
    EXPECT_NE(e.problem().find(c.problem_part), std::string::npos) << e.what();
    // The message a user reads carries all three.
    EXPECT_NE(std::string(e.what()).find("test.json: " + c.field + ": "), std::string::npos)
        << e.what();
  }
}

TEST(Scenario, StaticBoxErrors) {
  auto with_static = [](const std::string& obj) {
    return R"({"format": "safeflight-scenario/1", "name": "t",
               "geofence": {"min": [0, -2, 0], "max": [10, 2, 3]}, "static": [)" +
           obj + R"(], "uav": {"start_m": [1, 0, 1]}})";
  };
  auto e = errorOf(with_static(R"({"name": "w", "kind": "door", "min": [0,0,0], "max": [1,1,1]})"));
  EXPECT_EQ(e.field(), "/static/0/kind");
  e = errorOf(with_static(R"({"name": "w", "kind": "wall", "min": [0,0,0], "max": [1,0,1]})"));
  EXPECT_EQ(e.field(), "/static/0/max");
  e = errorOf(with_static(R"({"name": "w", "kind": "wall", "min": [0,0,0], "max": [1,1,"x"]})"));
  EXPECT_EQ(e.field(), "/static/0/max/2");
}

TEST(Scenario, MissingFileIsAnError) {
  try {
    loadScenario("/nonexistent/scenario.json");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/scenario.json");
    EXPECT_NE(e.problem().find("cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace sf::sim

namespace sf::sim {
namespace {

// Every shipped scene is flyable as written: the start and the goal inside the
// geofence and at least 0.45 m from every static object (the corridor's 0.5 m
// from its walls), and no walker's path through a wall or pillar.
TEST(ShippedScenes, StartGoalAndEveryWalkerAreClearOfTheStatics) {
  int scenes = 0;
  for (const auto& e : std::filesystem::directory_iterator(kDir)) {
    if (e.path().extension() != ".json") continue;
    const Scenario s = loadScenario(e.path().string());
    ++scenes;
    SCOPED_TRACE(s.name);
    auto clearance = [&](const Eigen::Vector3d& p) {
      double d = 1e9;
      for (const StaticObject& o : s.statics) d = std::min(d, geometry::distance(o.box, p));
      return d;
    };
    EXPECT_TRUE(s.geofence.contains(s.start.position_m));
    EXPECT_GE(clearance(s.start.position_m), 0.45);
    if (s.goal_m) {
      EXPECT_TRUE(s.geofence.contains(*s.goal_m));
      EXPECT_GE(clearance(*s.goal_m), 0.45);
    }
    for (const PersonSpec& spec : s.people) {
      const PedestrianPath path(spec, BodyParams{});
      const double cycle = std::max(path.cycleTime(), 1.0);
      double worst = 1e9;
      for (double t = 0; t < cycle; t += 0.05)
        worst = std::min(worst, clearance(Eigen::Vector3d(path.at(t).position_m.x(),
                                                          path.at(t).position_m.y(), 1.0)));
      EXPECT_GT(worst, 0.25) << spec.name << " walks through something";
    }
  }
  EXPECT_GE(scenes, 15);  // the paper's four, the side corridor and the planner-safety ten
}

}  // namespace
}  // namespace sf::sim
