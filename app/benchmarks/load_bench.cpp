// `safeflight bench load`: concurrent REST clients (and event streams) on
// loopback against the real server while a mission flies, bounded in clients
// and time. Reports throughput, latency quantiles, errors, and the flight
// loop's timing without and with the load (is the vehicle's cycle disturbed?).

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/paths.hpp"
#include "bench/progress.hpp"
#include "bench/stats.hpp"
#include "planner_core/util/rng.hpp"
#include "server/agent/agent.hpp"
#include "server/agent/http_api.hpp"
#include "server/agent/log.hpp"
#include "sim/scenario.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <sys/resource.h>
#include <unistd.h>

namespace sf::app {

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct Kind {
  const char* name;
  const char* method;
  const char* path;
  const char* body;
  int expect;
  int weight;
};

// What phone apps and the page ask for, and some of what they get wrong.
const Kind kKinds[] = {
    {"GET /state", "GET", "/api/v1/state", nullptr, 200, 40},
    {"GET /world", "GET", "/api/v1/world", nullptr, 200, 15},
    {"GET /map", "GET", "/api/v1/map", nullptr, 200, 10},
    {"GET /missions", "GET", "/api/v1/missions", nullptr, 200, 10},
    {"GET /missions/m-1", "GET", "/api/v1/missions/m-1", nullptr, 200, 5},
    {"GET /skills", "GET", "/api/v1/skills", nullptr, 200, 5},
    {"GET /healthz", "GET", "/healthz", nullptr, 200, 5},
    {"POST /chat (busy)", "POST", "/api/v1/chat", R"({"text": "take off"})", 409, 5},
    {"POST /chat (bad JSON)", "POST", "/api/v1/chat", R"({"text": "take off)", 400, 5},
};

constexpr int kClientNice = 19;

struct Sample {
  int kind;
  double ms;
  bool ok;
};

json quantiles(const std::vector<double>& v) {
  return {{"median", bench::quantile(v, 0.5)},
          {"p90", bench::quantile(v, 0.9)},
          {"p99", bench::quantile(v, 0.99)},
          {"max", v.empty() ? 0.0 : *std::max_element(v.begin(), v.end())}};
}

}  // namespace

int loadBench(const Args& args) {
  cli::ArgParser p("safeflight bench load [options]",
                   "Concurrent REST clients on loopback against the server while a mission flies\n"
                   "(a patrol of the corridor among its walkers, the world at the wall clock's\n"
                   "pace, missions and events stored in SQLite). First the flight loop alone for\n"
                   "--seconds, then with the clients and event streams for --seconds more.");
  p.option("clients", "N", "concurrent REST clients, keep-alive (1-64)", "16")
      .option("streams", "N", "event streams with telemetry (0-16)", "4")
      .option("seconds", "S", "length of each phase (1-120)", "15")
      .option("seed", "N", "seed of the world and of the request mix", "1")
      .option("scenario", "FILE", "scenario JSON file", "scenarios/corridor.json")
      .flag("no-store", "without the SQLite store (no data_dir)")
      .flag("json", "print the result as one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const long long clients = p.getInt("clients"), streams = p.getInt("streams");
  const double seconds = p.getDouble("seconds");
  if (clients < 1 || clients > 64) throw cli::UsageError("--clients must be in [1, 64]");
  if (streams < 0 || streams > 16) throw cli::UsageError("--streams must be in [0, 16]");
  if (!(seconds >= 1 && seconds <= 120)) throw cli::UsageError("--seconds must be in [1, 120]");
  const auto seed = static_cast<std::uint64_t>(p.getInt("seed"));

  server::ServerConfig config;
  config.port = 0;
  config.seed = seed;
  config.voice.transcriber = "none";
  config.limits.max_sse_clients = 16;
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  const json patrol = json::parse(R"({"version": 1, "steps": [{"skill": "takeoff"},
      {"skill": "fly_path", "loop": 20, "waypoints": [{"landmark": "end_of_corridor"},
       {"landmark": "start"}]}]})");
  server::setLogSink([](const std::string&) {});

  // The same flight twice from the same seed (the world is paced by the wall
  // clock, so the two fly the same stretch of the patrol): alone, then with
  // the clients and streams. What changes in the flight loop is the load's.
  struct Flight {
    server::Agent::LoopSamples loop;
    double wall_s = 0, sim_s = 0;
    server::Agent::Truth truth;
  };
  std::vector<Sample> samples;
  std::atomic<long long> stream_bytes{0};
  auto fly = [&](bool load, const std::string& label) {
    Flight f;
    server::ServerConfig c = config;
    const auto dir = std::filesystem::temp_directory_path() /
                     ("safeflight-load-" + std::to_string(::getpid()) + "-" + label);
    std::filesystem::remove_all(dir);
    if (!p.has("no-store")) c.data_dir = dir.string();
    auto agent = std::make_unique<server::Agent>(c, scenario, server::makeBuiltinProvider());
    server::HttpApi api(*agent, c);
    const int port = api.bind();
    if (port < 0) throw std::runtime_error("cannot listen on loopback");
    agent->start();
    std::thread serving([&] { api.listen(); });
    httplib::Client control("127.0.0.1", port);
    control.set_read_timeout(10, 0);
    auto started =
        control.Post("/api/v1/missions", json{{"script", patrol}}.dump(), "application/json");
    if (!started || started->status != 201) throw std::runtime_error("the patrol did not start");
    std::this_thread::sleep_for(std::chrono::seconds(3));  // the take-off
    agent->takeLoopSamples();

    std::atomic<bool> stop{false};
    std::vector<std::thread> threads;
    std::mutex m;
    if (load) {
      for (long long i = 0; i < streams; ++i)
        threads.emplace_back([&, port] {
          ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kClientNice);
          httplib::Client sc("127.0.0.1", port);
          sc.set_read_timeout(30, 0);
          sc.Get("/api/v1/events", [&](const char*, std::size_t n) {
            stream_bytes += static_cast<long long>(n);
            return !stop.load();
          });
        });
      int total_weight = 0;
      for (const Kind& k : kKinds) total_weight += k.weight;
      for (long long i = 0; i < clients; ++i)
        threads.emplace_back([&, i, port, total_weight] {
          // The clients stand in for phones elsewhere: below the server's threads.
          ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kClientNice);
          util::Rng rng(util::deriveSeed(seed, static_cast<std::uint64_t>(i), 7));
          httplib::Client cl("127.0.0.1", port);
          cl.set_keep_alive(true);
          cl.set_tcp_nodelay(true);
          cl.set_read_timeout(30, 0);
          std::vector<Sample> mine;
          while (!stop.load()) {
            int pick = static_cast<int>(rng.uniform(0, total_weight)), k = 0;
            while (pick >= kKinds[k].weight) pick -= kKinds[k++].weight;
            const Kind& kind = kKinds[k];
            const auto t0 = Clock::now();
            auto r = std::string(kind.method) == "GET"
                         ? cl.Get(kind.path)
                         : cl.Post(kind.path, kind.body, "application/json");
            const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
            mine.push_back({k, ms, r && r->status == kind.expect});
          }
          std::lock_guard lock(m);
          samples.insert(samples.end(), mine.begin(), mine.end());
        });
    }
    const auto t0 = Clock::now();
    const double sim0 = agent->truth().time_s;
    {
      bench::ProgressBar bar(label, static_cast<long long>(seconds));
      for (int s = 0; s < static_cast<int>(seconds); ++s) {
        bar.update(s);
        std::this_thread::sleep_for(std::chrono::seconds(1));
      }
      bar.finish();
    }
    stop = true;
    f.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    f.sim_s = agent->truth().time_s - sim0;
    f.loop = agent->takeLoopSamples();
    for (auto& t : threads) t.join();
    f.truth = agent->truth();
    api.stop();
    serving.join();
    agent->stop();
    agent.reset();
    std::filesystem::remove_all(dir);
    return f;
  };
  const Flight alone = fly(false, "alone");
  const Flight loaded_flight = fly(true, "under load");
  server::setLogSink(nullptr);
  const auto& base = alone.loop;
  const auto& loaded = loaded_flight.loop;
  const double base_wall = alone.wall_s, base_sim = alone.sim_s;
  const double load_wall = loaded_flight.wall_s, load_sim = loaded_flight.sim_s;
  const auto truth = loaded_flight.truth;

  std::vector<double> all;
  std::map<int, std::vector<double>> by_kind;
  std::map<int, int> errors_by_kind;
  long long errors = 0;
  for (const Sample& s : samples) {
    all.push_back(s.ms);
    by_kind[s.kind].push_back(s.ms);
    if (!s.ok) {
      ++errors;
      ++errors_by_kind[s.kind];
    }
  }
  const double rps = static_cast<double>(samples.size()) / load_wall;
  const double period_ms = 1000.0 / scenario.camera.rate_hz;
  auto overruns = [&](const server::Agent::LoopSamples& l) {
    long long n = 0;
    for (std::size_t i = 0; i < l.tick_ms.size(); ++i)
      if (l.commands_ms[i] + l.tick_ms[i] > period_ms) ++n;
    return n;
  };
  auto loopJson = [&](const server::Agent::LoopSamples& l, double wall, double sim) {
    return json{{"ticks", l.tick_ms.size()},       {"sim_per_wall", sim / wall},
                {"tick_ms", quantiles(l.tick_ms)}, {"commands_ms", quantiles(l.commands_ms)},
                {"late_ms", quantiles(l.late_ms)}, {"over_period", overruns(l)}};
  };
  const json result = {{"benchmark", "load"},
                       {"clients", clients},
                       {"streams", streams},
                       {"seconds", seconds},
                       {"seed", seed},
                       {"requests", samples.size()},
                       {"requests_per_s", rps},
                       {"errors", errors},
                       {"latency_ms", quantiles(all)},
                       {"stream_bytes", stream_bytes.load()},
                       {"flight_loop",
                        {{"period_ms", period_ms},
                         {"loop_nice", loaded.nice},
                         {"baseline", loopJson(base, base_wall, base_sim)},
                         {"under_load", loopJson(loaded, load_wall, load_sim)}}},
                       {"mission_running_at_end", truth.mission_running},
                       {"collided", truth.collided}};
  if (p.has("json")) {
    std::cout << result.dump(2) << "\n";
  } else {
    std::printf(
        "load: %lld REST clients (keep-alive) + %lld event streams, %.0f s on loopback, during "
        "a patrol mission (%s, builtin provider, %s)\n"
        "(the clients share this machine's cores: they run at nice 19, the server's workers "
        "at nice 10, the flight loop at %d)\n\n",
        clients, streams, load_wall, scenario.name.c_str(),
        p.has("no-store") ? "no store" : "SQLite store", loaded.nice);
    std::printf("requests %zu (%.0f per second), errors %lld, streamed %.1f MB\n\n", samples.size(),
                rps, errors, static_cast<double>(stream_bytes.load()) / 1e6);
    std::printf("%-24s %8s %8s %8s %8s %8s %7s\n", "latency, ms", "count", "median", "p90", "p99",
                "max", "errors");
    auto row = [&](const std::string& name, const std::vector<double>& v, int errs) {
      std::printf("%-24s %8zu %8.2f %8.2f %8.2f %8.1f %7d\n", name.c_str(), v.size(),
                  bench::quantile(v, 0.5), bench::quantile(v, 0.9), bench::quantile(v, 0.99),
                  v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()), errs);
    };
    row("all", all, static_cast<int>(errors));
    for (const auto& [k, v] : by_kind) row(kKinds[k].name, v, errors_by_kind[k]);
    std::printf("\nflight loop (period %.1f ms)       %12s %12s\n", period_ms, "alone",
                "under load");
    auto line = [&](const char* what, double a, double b) {
      std::printf("%-34s %12.2f %12.2f\n", what, a, b);
    };
    auto q = [](const std::vector<double>& v, double x) { return bench::quantile(v, x); };
    line("tick work, median ms", q(base.tick_ms, 0.5), q(loaded.tick_ms, 0.5));
    line("tick work, p99 ms", q(base.tick_ms, 0.99), q(loaded.tick_ms, 0.99));
    line("commands before tick, median ms", q(base.commands_ms, 0.5), q(loaded.commands_ms, 0.5));
    line("commands before tick, p99 ms", q(base.commands_ms, 0.99), q(loaded.commands_ms, 0.99));
    line("commands before tick, max ms",
         base.commands_ms.empty()
             ? 0
             : *std::max_element(base.commands_ms.begin(), base.commands_ms.end()),
         loaded.commands_ms.empty()
             ? 0
             : *std::max_element(loaded.commands_ms.begin(), loaded.commands_ms.end()));
    line("start late vs schedule, p99 ms", q(base.late_ms, 0.99), q(loaded.late_ms, 0.99));
    line("ticks over one period", static_cast<double>(overruns(base)),
         static_cast<double>(overruns(loaded)));
    line("simulated s per wall-clock s", base_sim / base_wall, load_sim / load_wall);
    std::printf("\nmission still flying at the end: %s; collision: %s\n",
                truth.mission_running ? "yes" : "no", truth.collided ? "yes" : "no");
  }
  return errors == 0 ? 0 : 1;
}

}  // namespace sf::app
