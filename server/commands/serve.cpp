// `safeflight serve`: the HTTP server. For now it loads the scenario and answers
// GET /healthz; the agent API comes with the server issue.

#include "server/cli.hpp"
#include "server/commands/commands.hpp"
#include "server/paths.hpp"
#include "sim/scenario.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <csignal>
#include <iostream>

namespace sf::commands {

namespace {
std::atomic<httplib::Server*> g_server{nullptr};
extern "C" void stopOnSignal(int) {
  stopServing();
}
}  // namespace

void stopServing() {
  if (httplib::Server* s = g_server.load()) s->stop();
}

int serve(const Args& args) {
  cli::ArgParser p("safeflight serve [options]",
                   "Starts the safeflight HTTP server on HOST:PORT with the scenario's simulated\n"
                   "world. Stops on SIGINT or SIGTERM.");
  p.option("host", "HOST", "listen address", "127.0.0.1")
      .option("port", "PORT", "listen port", "8080")
      .option("scenario", "FILE", "scenario JSON file", "scenarios/corridor.json");
  if (!p.parse(args, std::cout)) return 0;
  const long long port = p.getInt("port");
  if (port < 1 || port > 65535) throw cli::UsageError("--port must be in [1, 65535]");
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));

  httplib::Server server;
  server.Get("/healthz", [&](const httplib::Request&, httplib::Response& res) {
    res.set_content(nlohmann::json{{"status", "ok"}, {"scenario", scenario.name}}.dump(),
                    "application/json");
  });
  server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (res.status == 404) {
      res.set_content(
          nlohmann::json{{"error", {{"code", "not_found"}, {"message", "no route " + req.path}}}}
              .dump(),
          "application/json");
    }
  });
  if (!server.bind_to_port(p.get("host"), static_cast<int>(port))) {
    std::cerr << "safeflight serve: cannot listen on " << p.get("host") << ":" << port << "\n";
    return 1;
  }
  g_server = &server;
  std::signal(SIGINT, stopOnSignal);
  std::signal(SIGTERM, stopOnSignal);
  std::cerr << "safeflight serving " << scenario.name << " on http://" << p.get("host") << ":"
            << port << "\n";
  server.listen_after_bind();
  g_server = nullptr;
  return 0;
}

}  // namespace sf::commands
