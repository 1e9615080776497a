// Each skill's arguments: good calls pass with defaults filled in, bad ones are
// refused with the field's path; the JSON Schemas say the same as validation.

#include "skills/skill_library.hpp"

#include "test_world.hpp"

#include <gtest/gtest.h>

namespace sf::skills {
namespace {

using nlohmann::json;

using testing::corridor;

std::vector<Problem> problemsOf(const json& step) {
  std::vector<Problem> p;
  validateCall(step, corridor(), "/steps/0", p);
  return p;
}

bool accepted(const json& step) {
  return problemsOf(step).empty();
}

std::string firstPath(const json& step) {
  const auto p = problemsOf(step);
  return p.empty() ? "" : p.front().path;
}

TEST(SkillLibrary, HasEverySkillOfTheContractWithASchema) {
  const std::vector<std::string> names = {"takeoff", "land",   "goto",        "move",
                                          "turn",    "hover",  "scan",        "detect",
                                          "count",   "report", "return_home", "fly_path"};
  ASSERT_EQ(skillLibrary().size(), names.size());
  for (const auto& n : names) {
    const SkillSpec* s = findSkill(n);
    ASSERT_NE(s, nullptr) << n;
    const json schema = argumentSchema(*s);
    EXPECT_EQ(schema["type"], "object");
    EXPECT_EQ(schema["additionalProperties"], false) << n;
  }
  const WorldInfo w = corridor();
  const json lib = libraryJson(&w);
  EXPECT_EQ(lib.size(), names.size());
  // World-dependent ranges: the landmark enum and the altitude limit.
  const json go = argumentSchema(*findSkill("goto"), &w);
  EXPECT_EQ(go["properties"]["landmark"]["enum"], json({"start", "end_of_corridor"}));
  EXPECT_DOUBLE_EQ(argumentSchema(*findSkill("takeoff"), &w)["properties"]["altitude_m"]["maximum"],
                   2.7);
}

TEST(SkillLibrary, TakeoffAltitudeRangeAndDefault) {
  std::vector<Problem> p;
  const json args = validateCall({{"skill", "takeoff"}}, corridor(), "/s", p);
  EXPECT_TRUE(p.empty());
  EXPECT_DOUBLE_EQ(args["altitude_m"].get<double>(), 1.2);
  EXPECT_TRUE(accepted({{"skill", "takeoff"}, {"altitude_m", 2.5}}));
  EXPECT_EQ(firstPath({{"skill", "takeoff"}, {"altitude_m", 0.2}}), "/steps/0/altitude_m");
  const auto high = problemsOf({{"skill", "takeoff"}, {"altitude_m", 12}});
  ASSERT_EQ(high.size(), 1u);
  EXPECT_NE(high[0].message.find("altitude limit"), std::string::npos) << high[0].message;
  EXPECT_EQ(firstPath({{"skill", "takeoff"}, {"altitude_m", "high"}}), "/steps/0/altitude_m");
}

TEST(SkillLibrary, GotoNeedsExactlyOneKindOfTarget) {
  EXPECT_TRUE(accepted({{"skill", "goto"}, {"landmark", "end_of_corridor"}}));
  EXPECT_TRUE(accepted({{"skill", "goto"}, {"x_m", 3}, {"y_m", 1}}));
  EXPECT_TRUE(
      accepted({{"skill", "goto"}, {"x_m", 3}, {"y_m", 1}, {"z_m", 1.5}, {"speed_mps", 0.8}}));
  EXPECT_FALSE(accepted({{"skill", "goto"}}));
  EXPECT_FALSE(accepted({{"skill", "goto"}, {"x_m", 3}}));
  EXPECT_FALSE(accepted({{"skill", "goto"}, {"landmark", "start"}, {"x_m", 3}, {"y_m", 1}}));
  EXPECT_EQ(firstPath({{"skill", "goto"}, {"landmark", "the_moon"}}), "/steps/0/landmark");
  EXPECT_EQ(firstPath({{"skill", "goto"}, {"landmark", "start"}, {"speed_mps", 9}}),
            "/steps/0/speed_mps");
}

TEST(SkillLibrary, MoveTurnHoverScan) {
  EXPECT_TRUE(accepted({{"skill", "move"}, {"direction", "left"}, {"distance_m", 1}}));
  EXPECT_EQ(firstPath({{"skill", "move"}, {"direction", "sideways"}, {"distance_m", 1}}),
            "/steps/0/direction");
  EXPECT_EQ(firstPath({{"skill", "move"}, {"direction", "up"}}), "/steps/0/distance_m");
  EXPECT_EQ(firstPath({{"skill", "move"}, {"direction", "up"}, {"distance_m", -1}}),
            "/steps/0/distance_m");
  EXPECT_TRUE(accepted({{"skill", "turn"}, {"yaw_deg", -90}}));
  EXPECT_TRUE(accepted({{"skill", "turn"}, {"heading_deg", 180}}));
  EXPECT_FALSE(accepted({{"skill", "turn"}}));
  EXPECT_FALSE(accepted({{"skill", "turn"}, {"yaw_deg", 10}, {"heading_deg", 10}}));
  EXPECT_EQ(firstPath({{"skill", "turn"}, {"yaw_deg", 720}}), "/steps/0/yaw_deg");
  EXPECT_TRUE(accepted({{"skill", "hover"}, {"duration_s", 3}}));
  EXPECT_EQ(firstPath({{"skill", "hover"}, {"duration_s", 1e6}}), "/steps/0/duration_s");
  EXPECT_TRUE(accepted({{"skill", "scan"}}));
  EXPECT_EQ(firstPath({{"skill", "scan"}, {"sweep_deg", 5}}), "/steps/0/sweep_deg");
}

TEST(SkillLibrary, DetectCountReportFlyPath) {
  EXPECT_TRUE(accepted({{"skill", "count"}, {"class", "person"}, {"as", "people"}}));
  EXPECT_EQ(firstPath({{"skill", "count"}, {"class", "unicorn"}}), "/steps/0/class");
  EXPECT_EQ(firstPath({{"skill", "detect"}, {"as", "Bad Name!"}}), "/steps/0/as");
  EXPECT_TRUE(accepted({{"skill", "report"}, {"text", "hello"}}));
  EXPECT_EQ(firstPath({{"skill", "report"}}), "/steps/0/text");
  EXPECT_EQ(firstPath({{"skill", "report"}, {"text", std::string(600, 'x')}}), "/steps/0/text");
  EXPECT_TRUE(accepted({{"skill", "fly_path"},
                        {"waypoints", {{{"x_m", 2}, {"y_m", 0}}, {{"landmark", "start"}}}},
                        {"loop", 2}}));
  EXPECT_EQ(firstPath({{"skill", "fly_path"}, {"waypoints", json::array()}}), "/steps/0/waypoints");
  EXPECT_EQ(firstPath({{"skill", "fly_path"}, {"waypoints", {{{"x_m", 2}}}}}),
            "/steps/0/waypoints/0/y_m");
  EXPECT_EQ(firstPath({{"skill", "fly_path"}, {"waypoints", {{{"landmark", "nowhere"}}}}}),
            "/steps/0/waypoints/0/landmark");
  EXPECT_EQ(
      firstPath({{"skill", "fly_path"}, {"waypoints", {{{"landmark", "start"}}}}, {"loop", 1.5}}),
      "/steps/0/loop");
}

TEST(SkillLibrary, UnknownSkillsAndFieldsAreErrors) {
  const auto unknown = problemsOf({{"skill", "self_destruct"}});
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0].path, "/steps/0/skill");
  EXPECT_NE(unknown[0].message.find("takeoff"), std::string::npos);  // lists the real skills
  EXPECT_EQ(firstPath({{"skill", "land"}, {"speed", 3}}), "/steps/0/speed");
  EXPECT_EQ(firstPath({{"skill", 3}}), "/steps/0/skill");
  EXPECT_EQ(firstPath({{"altitude_m", 1}}), "/steps/0/skill");
  EXPECT_EQ(firstPath(json::array()), "/steps/0");
}

TEST(SkillLibrary, TargetsAreCheckedAgainstTheGeofenceAndAltitude) {
  const WorldInfo w = corridor();
  EXPECT_EQ(w.checkTarget({5, 0, 1.2}), "");
  EXPECT_NE(w.checkTarget({5, 1.9, 1.2}), "");  // inside the fence but within its margin
  EXPECT_NE(w.checkTarget({20, 0, 1.2}), "");
  EXPECT_NE(w.checkTarget({5, 0, 0.2}), "");
  EXPECT_NE(w.checkTarget({5, 0, 2.9}), "");
  EXPECT_NE(w.checkTarget({std::nan(""), 0, 1}), "");
}

}  // namespace
}  // namespace sf::skills
