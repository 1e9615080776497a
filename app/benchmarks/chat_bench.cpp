// `safeflight bench chat-latency`: the time from POST /api/v1/chat to the
// first streamed feedback, through the real HTTP server on loopback with the
// builtin provider and the world paced to the wall clock.

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/paths.hpp"
#include "bench/progress.hpp"
#include "bench/stats.hpp"
#include "server/agent/agent.hpp"
#include "server/agent/http_api.hpp"
#include "server/agent/log.hpp"
#include "sim/scenario.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <thread>

namespace sf::app {

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

/// The event stream, each event with the time it arrived.
class Listener {
 public:
  explicit Listener(int port) {
    thread_ = std::thread([this, port] {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(120, 0);
      c.Get("/api/v1/events?telemetry=0", [this](const char* data, std::size_t n) {
        const auto now = Clock::now();
        std::lock_guard lock(m_);
        connected_ = true;
        buffer_.append(data, n);
        for (std::size_t end; (end = buffer_.find("\n\n")) != std::string::npos;) {
          const std::string block = buffer_.substr(0, end);
          buffer_.erase(0, end + 2);
          const std::size_t d = block.find("data: ");
          if (d != std::string::npos && block.find("event: ") == std::string::npos)
            events_.push_back({now, json::parse(block.substr(d + 6), nullptr, false)});
        }
        cv_.notify_all();
        return !stop_.load();
      });
    });
  }
  ~Listener() {
    stop_ = true;
    thread_.join();
  }
  bool waitConnected() {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, std::chrono::seconds(5), [&] { return connected_; });
  }
  /// When the first event matching `pred` arrived (searching from `from`).
  std::optional<Clock::time_point> waitFor(const std::function<bool(const json&)>& pred,
                                           double seconds) {
    std::unique_lock lock(m_);
    std::optional<Clock::time_point> at;
    cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] {
      for (std::size_t i = seen_; i < events_.size(); ++i)
        if (pred(events_[i].second)) {
          at = events_[i].first;
          return true;
        }
      return false;
    });
    return at;
  }
  /// Forget what came so far (the next waits look at newer events only).
  void skip() {
    std::lock_guard lock(m_);
    seen_ = events_.size();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::string buffer_;
  std::vector<std::pair<Clock::time_point, json>> events_;
  std::size_t seen_ = 0;
  bool connected_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

double ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

}  // namespace

int chatLatencyBench(const Args& args) {
  cli::ArgParser p(
      "safeflight bench chat-latency [options]",
      "Time from POST /api/v1/chat to the first streamed feedback event, through the\n"
      "HTTP server on loopback with the builtin provider and the world paced to the\n"
      "wall clock. Alternates \"take off to 1 metre\" and \"land\", each waited to its\n"
      "end, so every request starts a mission.");
  p.option("requests", "N", "chat requests", "20")
      .option("scenario", "FILE", "scenario JSON file", "scenarios/corridor.json")
      .option("seed", "N", "seed of the world", "1")
      .option("sim-speed", "X", "simulated seconds per wall-clock second", "1")
      .flag("json", "print the result as one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const long long n = p.getInt("requests");
  if (n < 1 || n > 10000) throw cli::UsageError("--requests must be in [1, 10000]");

  server::ServerConfig config;
  config.port = 0;
  config.seed = static_cast<std::uint64_t>(p.getInt("seed"));
  config.sim_speed = p.getDouble("sim-speed");
  if (!(config.sim_speed >= 0.1 && config.sim_speed <= 20))
    throw cli::UsageError("--sim-speed must be in [0.1, 20]");
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  server::setLogSink([](const std::string&) {});  // the request log would drown the table
  server::Agent agent(config, scenario, server::makeBuiltinProvider());
  server::HttpApi api(agent, config);
  const int port = api.bind();
  if (port < 0) throw std::runtime_error("cannot listen on loopback");
  agent.start();
  std::thread serving([&] { api.listen(); });

  std::vector<double> to_reply, to_mission, to_response;
  int failures = 0;
  {
    Listener events(port);
    if (!events.waitConnected()) throw std::runtime_error("the event stream did not connect");
    httplib::Client client("127.0.0.1", port);
    client.set_read_timeout(30, 0);
    // A second for the world to settle, as a user's first words would: the first
    // frames after the start fault in the renderer's and the map's memory (one
    // tick of ~60 ms that a request would wait behind).
    std::this_thread::sleep_for(std::chrono::seconds(1));
    bench::ProgressBar bar("chat-latency", n);
    bool flying = false;
    for (long long i = 0; i < n; ++i) {
      bar.update(i);
      events.skip();
      const std::string text = flying ? "land" : "take off to 1 metre";
      const auto t0 = Clock::now();
      auto r = client.Post("/api/v1/chat", json{{"text", text}}.dump(), "application/json");
      const auto t1 = Clock::now();
      if (!r || r->status != 200) {
        ++failures;
        continue;
      }
      const json body = json::parse(r->body);
      const std::string id = body["mission"]["id"];
      const auto reply =
          events.waitFor([](const json& e) { return e.value("type", "") == "reply"; }, 5);
      const auto started = events.waitFor(
          [&](const json& e) {
            return e.value("type", "") == "mission_started" && e.value("mission_id", "") == id;
          },
          5);
      const auto done = events.waitFor(
          [&](const json& e) {
            return e.value("type", "") == "mission_finished" && e.value("mission_id", "") == id;
          },
          60);
      if (!reply || !started || !done) {
        ++failures;
        continue;
      }
      to_response.push_back(ms(t1 - t0));
      to_reply.push_back(ms(*reply - t0));
      to_mission.push_back(ms(*started - t0));
      flying = !flying;
    }
    bar.finish();
  }
  api.stop();
  serving.join();
  agent.stop();
  server::setLogSink(nullptr);

  auto row = [](const char* what, const std::vector<double>& v) {
    std::printf("%-38s %8.2f %8.2f %8.2f\n", what, bench::quantile(v, 0.5), bench::quantile(v, 0.9),
                v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
  };
  auto stats = [](const std::vector<double>& v) {
    return json{{"median_ms", bench::quantile(v, 0.5)},
                {"p90_ms", bench::quantile(v, 0.9)},
                {"max_ms", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}};
  };
  if (p.has("json")) {
    std::cout << json{{"benchmark", "chat-latency"},
                      {"requests", n},
                      {"measured", to_reply.size()},
                      {"failures", failures},
                      {"provider", "builtin"},
                      {"sim_speed", config.sim_speed},
                      {"first_feedback", stats(to_reply)},
                      {"mission_started", stats(to_mission)},
                      {"http_response", stats(to_response)}}
                     .dump(2)
              << "\n";
  } else {
    std::printf(
        "chat latency, builtin provider, %zu of %lld requests measured (%d failed), "
        "world at %.1fx wall clock\n\n",
        to_reply.size(), n, failures, config.sim_speed);
    std::printf("%-38s %8s %8s %8s\n", "from POST /api/v1/chat to", "median", "p90", "max");
    row("first streamed feedback (reply), ms", to_reply);
    row("mission_started event, ms", to_mission);
    row("the HTTP response, ms", to_response);
  }
  return failures == 0 ? 0 : 1;
}

}  // namespace sf::app
