// The server's configuration: file, environment and their precedence, strict
// checking with clear messages, and what must not start.

#include "server/agent/config.hpp"
#include "app/commands/commands.hpp"
#include "server/agent/provider.hpp"
#include "sim/scenario.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <gtest/gtest.h>

#include <map>

namespace sf::server {
namespace {

using nlohmann::json;

std::string errorOf(const json& j) {
  ServerConfig c;
  try {
    applyConfigJson(c, j, "test.json");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ServerConfig, FileKeysOverrideTheDefaults) {
  ServerConfig c;
  applyConfigJson(c,
                  {{"host", "0.0.0.0"},
                   {"port", 9000},
                   {"token", "0123456789abcdef0123"},
                   {"llm",
                    {{"provider", "openai"},
                     {"base_url", "http://llm:8000/v1"},
                     {"model", "m"},
                     {"retries", 4}}},
                   {"limits", {{"max_sse_clients", 4}, {"max_script_steps", 50}}}},
                  "test.json");
  EXPECT_EQ(c.host, "0.0.0.0");
  EXPECT_EQ(c.port, 9000);
  EXPECT_EQ(c.llm.provider, "openai");
  EXPECT_EQ(c.llm.retries, 4);
  EXPECT_EQ(c.limits.max_sse_clients, 4);
  EXPECT_EQ(c.limits.script.max_steps, 50);
  EXPECT_EQ(c.limits.max_text_chars, 2000u);  // untouched default
  EXPECT_EQ(check(c), "");
}

TEST(ServerConfig, MistakesNameTheKeyAndTheProblem) {
  EXPECT_EQ(errorOf({{"prot", 80}}),
            "test.json: /prot is not a known setting (see docs/server.md)");
  EXPECT_EQ(errorOf({{"port", "80"}}), "test.json: /port must be a number");
  EXPECT_EQ(errorOf({{"port", 70000}}), "test.json: /port must be in [1, 65535] (got 70000)");
  EXPECT_EQ(errorOf({{"llm", {{"provider", "gpt"}}}}),
            "test.json: /llm/provider must be one of builtin, openai (got \"gpt\")");
  EXPECT_EQ(errorOf({{"limits", {{"max_sse_clients", 2.5}}}}),
            "test.json: /limits/max_sse_clients must be a whole number");
  EXPECT_EQ(errorOf(json::array()), "test.json: must be an object");
  EXPECT_EQ(errorOf({{"voice", {{"vtln_warps", json::array()}}}}),
            "test.json: /voice/vtln_warps must be a non-empty array of numbers");
  EXPECT_EQ(errorOf({{"voice", {{"vtln_warps", {1.0, "x"}}}}}),
            "test.json: /voice/vtln_warps must be a non-empty array of numbers");
  EXPECT_EQ(errorOf({{"voice", {{"vtln_warps", {1.0, 2.0}}}}}),
            "test.json: /voice/vtln_warps values must be in [0.7, 1.5] (got 2)");
  {
    ServerConfig w;
    applyConfigJson(w, {{"voice", {{"vtln_warps", {1.0, 1.3}}}}}, "test.json");
    EXPECT_EQ(w.voice.vtln_warps, (std::vector<double>{1.0, 1.3}));
  }
  ServerConfig c;
  EXPECT_THROW(applyConfigFile(c, "/nonexistent/safeflight.json"), ConfigError);
}

TEST(ServerConfig, TheEnvironmentOverridesTheFileAndFindsTheKey) {
  ServerConfig c;
  applyConfigJson(c, {{"port", 9000}, {"llm", {{"model", "from-file"}}}}, "test.json");
  std::map<std::string, std::string> env = {{"SAFEFLIGHT_PORT", "9100"},
                                            {"SAFEFLIGHT_LLM_MODEL", "from-env"},
                                            {"OPENAI_API_KEY", "sk-env"}};
  applyEnvironment(c, [&](const char* name) -> const char* {
    auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
  EXPECT_EQ(c.port, 9100);
  EXPECT_EQ(c.llm.model, "from-env");
  EXPECT_EQ(c.llm.api_key, "sk-env");
  env = {{"SAFEFLIGHT_PORT", "ninety"}};
  EXPECT_THROW(applyEnvironment(c,
                                [&](const char* n) -> const char* {
                                  auto it = env.find(n);
                                  return it == env.end() ? nullptr : it->second.c_str();
                                }),
               ConfigError);
}

TEST(ServerConfig, BeyondLoopbackNeedsAToken) {
  ServerConfig c;
  EXPECT_EQ(check(c), "");
  c.host = "0.0.0.0";
  EXPECT_NE(check(c).find("needs a bearer token"), std::string::npos);
  c.token = "short";
  EXPECT_NE(check(c).find("too short"), std::string::npos);
  c.token = "a-token-of-twenty-chars";
  EXPECT_EQ(check(c), "");
  EXPECT_TRUE(isLoopback("127.0.0.1"));
  EXPECT_TRUE(isLoopback("::1"));
  EXPECT_FALSE(isLoopback("192.168.1.5"));
  // The command refuses to start, with the reason.
  EXPECT_EQ(app::serve({"--host", "0.0.0.0", "--port", "0"}), 1);
}

TEST(ServerConfig, TheOpenAiProviderNeedsItsEndpoint) {
  ServerConfig c;
  c.llm.provider = "openai";
  EXPECT_NE(check(c).find("llm.base_url"), std::string::npos);
  c.llm.base_url = "ftp://x";
  EXPECT_NE(check(c).find("http://"), std::string::npos);
  c.llm.base_url = "http://127.0.0.1:1/v1";
  EXPECT_NE(check(c).find("llm.model"), std::string::npos);
}

TEST(ServerConfig, RedactedHidesSecrets) {
  ServerConfig c;
  c.token = "secret-token-123456";
  c.llm.api_key = "sk-secret";
  const std::string text = redacted(c).dump();
  EXPECT_EQ(text.find("secret-token"), std::string::npos);
  EXPECT_EQ(text.find("sk-secret"), std::string::npos);
  EXPECT_NE(text.find("(set)"), std::string::npos);
}

// The few-shot examples teach the model the script format: each must be valid
// in any world, from landed when it takes off, else from flying.
TEST(Prompts, TheExamplesAreValidScripts) {
  const Prompts p = loadPrompts(std::string(SAFEFLIGHT_SOURCE_DIR) + "/prompts");
  for (const char* scenario : {"corridor", "scene2"}) {
    const auto world = skills::worldInfo(vehicle::siteOf(sim::loadScenario(
        std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/" + scenario + ".json")));
    std::size_t checked = 0;
    for (const auto& ex : p.examples) {
      if (!ex.contains("script")) continue;  // a reply without a script (a question, a refusal)
      ++checked;
      skills::VehicleSnapshot v;
      v.position_m =
          world.landmarks.empty() ? Eigen::Vector3d(1, 0, 1.2) : world.landmarks[0].position_m;
      v.flying = ex["script"]["steps"][0]["skill"] != "takeoff";
      if (!v.flying) v.position_m.z() = 0;
      const auto r = skills::validateScript(ex["script"], world, v);
      EXPECT_TRUE(r.ok()) << scenario << ": " << ex["user"] << "\n" << skills::toString(r.problems);
    }
    // The shipped prompts teach two scripts (and one refusal): none checked is a failure.
    EXPECT_GE(checked, 2u) << "examples with a script";
  }
}

TEST(Prompts, TheSystemPromptIsFilledIn) {
  const Prompts p = loadPrompts(std::string(SAFEFLIGHT_SOURCE_DIR) + "/prompts");
  const auto world = skills::worldInfo(vehicle::siteOf(
      sim::loadScenario(std::string(SAFEFLIGHT_SOURCE_DIR) + "/scenarios/scene2.json")));
  ChatContext ctx;
  ctx.world = &world;
  ctx.vehicle_text = "Landed at (0.0, 0.0, 0.0).";
  const std::string s = renderSystemPrompt(p, ctx);
  EXPECT_EQ(s.find("{{"), std::string::npos);
  EXPECT_NE(s.find("behind_wall"), std::string::npos);
  EXPECT_NE(s.find("altitude_m (number, optional"), std::string::npos);
  EXPECT_NE(s.find("Landed at (0.0, 0.0, 0.0)."), std::string::npos);
  for (const auto& skill : skills::skillLibrary())
    EXPECT_NE(s.find("- " + skill.name + ":"), std::string::npos) << skill.name;
}

TEST(Prompts, MissingOrBrokenPromptFilesAreConfigErrors) {
  EXPECT_THROW(loadPrompts("/nonexistent"), ConfigError);
  const Prompts p = loadPrompts(std::string(SAFEFLIGHT_SOURCE_DIR) + "/prompts");
  EXPECT_GE(p.examples.size(), 2u);
}

}  // namespace
}  // namespace sf::server
