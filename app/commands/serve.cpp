// `safeflight serve`: the agent server (docs/server.md, docs/api.md) over the
// simulated world.

#include "app/cli.hpp"
#include "app/commands/commands.hpp"
#include "app/paths.hpp"
#include "server/agent/agent.hpp"
#include "server/agent/http_api.hpp"
#include "server/agent/log.hpp"
#include "sim/scenario.hpp"

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>

namespace sf::app {

namespace {
std::atomic<server::HttpApi*> g_api{nullptr};
extern "C" void stopOnSignal(int) {
  stopServing();
}
}  // namespace

void stopServing() {
  if (server::HttpApi* api = g_api.load()) api->stop();
}

int serve(const Args& args) {
  cli::ArgParser p(
      "safeflight serve [--config FILE] [options]",
      "Starts the agent server: the REST API and event stream of docs/api.md over the\n"
      "scenario's simulated world, paced to the wall clock. Settings come from the\n"
      "defaults, then the config file (--config or $SAFEFLIGHT_CONFIG), then SAFEFLIGHT_*\n"
      "environment variables, then these flags (docs/server.md). Listening beyond\n"
      "loopback needs a bearer token. Stops on SIGINT or SIGTERM.");
  p.option("config", "FILE", "JSON config file", "")
      .option("host", "HOST", "listen address (default 127.0.0.1)", "")
      .option("port", "PORT", "listen port (default 8080; 0 picks a free one)", "")
      .option("scenario", "FILE", "scenario JSON file (default scenarios/corridor.json)", "")
      .option("seed", "N", "seed of the world (default 1)", "")
      .option("data-dir", "DIR", "write each finished mission to DIR/missions/ID.json", "")
      .option("provider", "NAME", "LLM provider: builtin or openai (default builtin)", "")
      .option("sim-speed", "X", "simulated seconds per wall-clock second (default 1)", "");
  if (!p.parse(args, std::cout)) return 0;

  server::ServerConfig c;
  std::string config_file = p.get("config");
  if (config_file.empty())
    if (const char* v = std::getenv("SAFEFLIGHT_CONFIG"); v && *v) config_file = v;
  nlohmann::json flags = nlohmann::json::object();
  try {
    if (!config_file.empty()) server::applyConfigFile(c, config_file);
    server::applyEnvironment(c, [](const char* name) { return std::getenv(name); });
    if (!p.get("host").empty()) flags["host"] = p.get("host");
    if (!p.get("port").empty()) {
      const long long port = p.getInt("port");
      if (port < 0 || port > 65535) throw cli::UsageError("--port must be in [0, 65535]");
      c.port = static_cast<int>(port);
    }
    if (!p.get("scenario").empty()) flags["scenario"] = p.get("scenario");
    if (!p.get("seed").empty()) flags["seed"] = p.getInt("seed");
    if (!p.get("data-dir").empty()) flags["data_dir"] = p.get("data-dir");
    if (!p.get("provider").empty()) flags["llm"]["provider"] = p.get("provider");
    if (!p.get("sim-speed").empty()) flags["sim_speed"] = p.getDouble("sim-speed");
    server::applyConfigJson(c, flags, "command line");
  } catch (const server::ConfigError& e) {
    std::cerr << "safeflight serve: " << e.what() << "\n";
    return 1;
  }
  if (const std::string why = server::check(c); !why.empty()) {
    std::cerr << "safeflight serve: refusing to start: " << why << "\n";
    return 1;
  }
  c.llm.prompts_dir = paths::resolve(c.llm.prompts_dir);
  if (!c.web_dir.empty()) c.web_dir = paths::resolve(c.web_dir);
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(c.scenario));
  std::unique_ptr<server::Provider> provider;
  try {
    provider = server::makeProvider(c.llm);
  } catch (const server::ConfigError& e) {
    std::cerr << "safeflight serve: " << e.what() << "\n";
    return 1;
  }

  std::unique_ptr<server::Agent> owned;
  try {
    owned = std::make_unique<server::Agent>(c, scenario, std::move(provider));
  } catch (const server::StoreError& e) {
    std::cerr << "safeflight serve: the mission store: " << e.what() << "\n";
    return 1;
  }
  server::Agent& agent = *owned;
  server::HttpApi api(agent, c);
  const int port = api.bind();
  if (port < 0) {
    std::cerr << "safeflight serve: cannot listen on " << c.host << ":" << c.port
              << " (in use, or not an address of this machine)\n";
    return 1;
  }
  agent.start();
  g_api = &api;
  std::signal(SIGINT, stopOnSignal);
  std::signal(SIGTERM, stopOnSignal);
  server::logConfig(c);
  server::log("safeflight serving " + scenario.name + " with the " + agent.providerName() +
              " provider on http://" + c.host + ":" + std::to_string(port) +
              (c.token.empty() ? "" : " (bearer token required)"));
  const bool ok = api.listen();
  g_api = nullptr;
  api.stop();
  agent.stop();
  server::log("safeflight stopped");
  return ok ? 0 : 1;
}

}  // namespace sf::app
