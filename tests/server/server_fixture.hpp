#pragma once
// What the server tests share: the agent server in-process on a free port, an
// event-stream client, and a mock OpenAI-compatible LLM server with canned
// completions.

#include "planner_core/util/wall_clock.hpp"
#include "server/agent/agent.hpp"
#include "server/agent/http_api.hpp"
#include "sim/scenario.hpp"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace sf::server::testing {

using nlohmann::json;
const std::string kSource = SAFEFLIGHT_SOURCE_DIR;

/// How much longer than on an idle machine a wall-clock wait may take: a
/// second `make test` on the same cores, or the sanitizers, slow everything
/// down. A passing test returns as soon as its condition holds, so the bound
/// only says how long a failing one waits.
inline constexpr double kWallSlack = 4.0 * (util::kWallClockScale > 1.0 ? 5.0 : 1.0);

/// Polls `done` every 10 ms until it holds or `seconds` (× kWallSlack) pass.
/// For what takes no simulated time (a connection, a file after its event);
/// what the world does is waited for in simulated time (waitSim, waitEvent).
inline bool waitFor(const std::function<bool()>& done, double seconds) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds * kWallSlack);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

/// A config for tests: loopback, any free port, the world 5x faster than real,
/// no transcriber.
inline ServerConfig testConfig() {
  ServerConfig c;
  c.port = 0;
  c.sim_speed = 5.0;
  c.llm.prompts_dir = kSource + "/prompts";
  c.web_dir = kSource + "/web";
  c.voice.transcriber = "none";  // loading the speech models takes a while; voice tests turn it on
  return c;
}

/// The agent server, serving on its own thread until destroyed.
class TestServer {
 public:
  TestServer(const ServerConfig& config, std::unique_ptr<Provider> provider,
             const std::string& scenario = "corridor")
      : config_(config) {
    const sim::Scenario s = sim::loadScenario(kSource + "/scenarios/" + scenario + ".json");
    agent_ = std::make_unique<Agent>(config_, s, std::move(provider));
    api_ = std::make_unique<HttpApi>(*agent_, config_);
    port_ = api_->bind();
    if (port_ <= 0) throw std::runtime_error("cannot bind the test server");
    agent_->start();
    thread_ = std::thread([this] { api_->listen(); });
    httplib::Client c("127.0.0.1", port_);
    waitFor([&] { return static_cast<bool>(c.Get("/healthz")); }, 5.0);
  }
  /// Polls `done` until it holds or the world has flown `sim_seconds` more
  /// of its simulated time, however slowly it runs (a busy machine, the
  /// sanitizers); gives up early only when the world stops.
  bool waitSim(const std::function<bool()>& done, double sim_seconds) const {
    using clock = std::chrono::steady_clock;
    const auto stall = std::chrono::duration<double>(60.0 * kWallSlack);
    const double start = agent_->truth().time_s;
    double last = start;
    auto progressed = clock::now();
    while (!done()) {
      const double now = agent_->truth().time_s;
      if (now > last) {
        last = now;
        progressed = clock::now();
      }
      if (now - start > sim_seconds || clock::now() - progressed > stall) return done();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
  }
  ~TestServer() {
    api_->stop();
    thread_.join();
    agent_->stop();
  }
  int port() const { return port_; }
  Agent& agent() { return *agent_; }
  HttpApi& api() { return *api_; }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    // Long: on a busy machine a transcription alone can take tens of seconds.
    c.set_read_timeout(120, 0);
    if (!config_.token.empty()) c.set_bearer_token_auth(config_.token.c_str());
    return c;
  }
  /// POST with a JSON body; the status and the parsed answer.
  std::pair<int, json> post(const std::string& path, const json& body) const {
    auto c = client();
    auto r = c.Post(path.c_str(), body.dump(), "application/json");
    if (!r) return {0, nullptr};
    return {r->status, json::parse(r->body, nullptr, false)};
  }
  std::pair<int, json> get(const std::string& path) const {
    auto c = client();
    auto r = c.Get(path.c_str());
    if (!r) return {0, nullptr};
    return {r->status, json::parse(r->body, nullptr, false)};
  }

 private:
  ServerConfig config_;
  std::unique_ptr<Agent> agent_;
  std::unique_ptr<HttpApi> api_;
  int port_ = -1;
  std::thread thread_;
};

/// Reads /api/v1/events on its own thread and keeps what arrives. With telemetry
/// on (the default) data comes every 200 ms, so close() ends it that quickly.
class EventStream {
 public:
  struct Frame {
    std::string id, event, data;
  };

  EventStream(int port, const std::string& query = "", const httplib::Headers& headers = {}) {
    thread_ = std::thread([=, this] {
      httplib::Client c("127.0.0.1", port);
      c.set_read_timeout(60, 0);
      auto r = c.Get(("/api/v1/events" + query).c_str(), headers,
                     [&](const httplib::Response& res) {
                       status_ = res.status;
                       return true;
                     },
                     [&](const char* data, std::size_t n) {
                       connected_ = true;
                       feed(std::string(data, n));
                       return !stop_.load();
                     });
      if (r && status_ == 0) status_ = r->status;
      if (r && r->status != 200) error_body_ = r->body;
      finished_ = true;
    });
  }
  ~EventStream() { close(); }
  void close() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  /// True once the server's first bytes arrived.
  bool waitConnected(double seconds = 5.0) {
    return waitFor([&] { return connected_.load() || finished_.load(); }, seconds) &&
           connected_.load();
  }
  int status() const { return status_; }
  bool finished() const { return finished_; }
  std::vector<json> events() const {
    std::lock_guard lock(m_);
    std::vector<json> out;
    for (const auto& f : frames_)
      if (f.event.empty() && !f.data.empty()) out.push_back(json::parse(f.data));
    return out;
  }
  std::vector<Frame> frames() const {
    std::lock_guard lock(m_);
    return frames_;
  }
  /// The server's simulated time as the stream last told it (telemetry comes
  /// every 200 ms); NaN before the first.
  double simTime() const {
    std::lock_guard lock(m_);
    return sim_t_s_;
  }
  /// The first event of `type` (and mission, when given), waiting for it up to
  /// `sim_seconds` of the server's simulated time (as the stream reports it),
  /// however slowly the world runs; gives up early only when the world stops
  /// (no simulated progress for a minute of wall clock, × kWallSlack).
  std::optional<json> waitEvent(const std::string& type, double sim_seconds,
                                const std::string& mission = "") {
    auto find = [&]() -> std::optional<json> {
      for (const auto& e : events())
        if (e.value("type", "") == type &&
            (mission.empty() || e.value("mission_id", "") == mission))
          return e;
      return std::nullopt;
    };
    using clock = std::chrono::steady_clock;
    const auto stall = std::chrono::duration<double>(60.0 * kWallSlack);
    double start = simTime(), last = start;
    auto progressed = clock::now();
    while (true) {
      if (auto e = find()) return e;
      const double now = simTime();
      if (std::isnan(start)) start = now;
      if (!std::isnan(now) && now > last) {
        last = now;
        progressed = clock::now();
      }
      if (!std::isnan(now) && now - start > sim_seconds) break;
      if (clock::now() - progressed > stall || finished_.load()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return find();
  }

 private:
  void feed(const std::string& chunk) {
    std::lock_guard lock(m_);
    buffer_ += chunk;
    for (std::size_t end; (end = buffer_.find("\n\n")) != std::string::npos;) {
      const std::string block = buffer_.substr(0, end);
      buffer_.erase(0, end + 2);
      Frame f;
      std::size_t at = 0;
      while (at <= block.size()) {
        std::size_t nl = block.find('\n', at);
        if (nl == std::string::npos) nl = block.size();
        const std::string line = block.substr(at, nl - at);
        at = nl + 1;
        auto value = [&](std::size_t k) {
          std::string v = line.substr(k);
          if (!v.empty() && v[0] == ' ') v.erase(0, 1);
          return v;
        };
        if (line.rfind("id:", 0) == 0)
          f.id = value(3);
        else if (line.rfind("event:", 0) == 0)
          f.event = value(6);
        else if (line.rfind("data:", 0) == 0)
          f.data += value(5);
      }
      if (!f.data.empty() || !f.id.empty()) frames_.push_back(f);
      if (f.event == "telemetry") {
        const json t = json::parse(f.data, nullptr, false);
        if (t.is_object() && t.contains("t_s") && t["t_s"].is_number())
          sim_t_s_ = t["t_s"].get<double>();
      }
    }
  }

  mutable std::mutex m_;
  double sim_t_s_ = std::numeric_limits<double>::quiet_NaN();
  std::string buffer_;
  std::vector<Frame> frames_;
  std::atomic<bool> stop_{false}, connected_{false}, finished_{false};
  std::atomic<int> status_{0};
  std::string error_body_;
  std::thread thread_;
};

/// An OpenAI-compatible chat-completions server with canned answers: each
/// request gets the next handler, the last one repeating.
class MockLlm {
 public:
  using Handler = std::function<void(const json& request, httplib::Response& res)>;

  MockLlm() {
    server_.Post("/v1/chat/completions",
                 [this](const httplib::Request& req, httplib::Response& res) {
                   Handler h;
                   json body;
                   {
                     std::lock_guard lock(m_);
                     requests_.push_back(json::parse(req.body, nullptr, false));
                     authorization_.push_back(req.get_header_value("Authorization"));
                     if (handlers_.empty()) {
                       res.status = 500;
                       return;
                     }
                     h = handlers_[std::min(next_, handlers_.size() - 1)];
                     ++next_;
                     body = requests_.back();
                   }
                   h(body, res);
                 });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    waitFor([&] { return server_.is_running(); }, 5.0);
  }
  ~MockLlm() {
    server_.stop();
    thread_.join();
  }
  void answer(std::vector<Handler> handlers) {
    std::lock_guard lock(m_);
    handlers_ = std::move(handlers);
    next_ = 0;
  }
  std::string baseUrl() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  std::size_t calls() const {
    std::lock_guard lock(m_);
    return requests_.size();
  }
  json request(std::size_t i) const {
    std::lock_guard lock(m_);
    return requests_.at(i);
  }
  std::string authorization(std::size_t i) const {
    std::lock_guard lock(m_);
    return authorization_.at(i);
  }

  /// A completion whose message calls `tool` with `arguments` (JSON text).
  static Handler toolCall(const std::string& arguments, const std::string& tool = "run_script") {
    return [=](const json&, httplib::Response& res) {
      const json msg = {
          {"role", "assistant"},
          {"content", nullptr},
          {"tool_calls",
           json::array({{{"id", "call_1"},
                         {"type", "function"},
                         {"function", {{"name", tool}, {"arguments", arguments}}}}})}};
      res.set_content(completion(msg).dump(), "application/json");
    };
  }
  /// A run_script call with this reply and script.
  static Handler script(const json& script, const std::string& reply = "On it.") {
    return toolCall(json{{"reply", reply}, {"script", script}}.dump());
  }
  static Handler text(const std::string& content) {
    return [=](const json&, httplib::Response& res) {
      res.set_content(completion({{"role", "assistant"}, {"content", content}}).dump(),
                      "application/json");
    };
  }
  static Handler status(int code, const std::string& body = "{}") {
    return [=](const json&, httplib::Response& res) {
      res.status = code;
      res.set_content(body, "application/json");
    };
  }
  static Handler raw(const std::string& body) {
    return [=](const json&, httplib::Response& res) { res.set_content(body, "application/json"); };
  }
  static Handler slow(double seconds, Handler then) {
    return [=](const json& req, httplib::Response& res) {
      std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
      then(req, res);
    };
  }
  static json completion(const json& message) {
    return {{"id", "chatcmpl-test"},
            {"object", "chat.completion"},
            {"model", "mock"},
            {"choices",
             json::array({{{"index", 0}, {"message", message}, {"finish_reason", "stop"}}})}};
  }

 private:
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
  mutable std::mutex m_;
  std::vector<Handler> handlers_;
  std::size_t next_ = 0;
  std::vector<json> requests_;
  std::vector<std::string> authorization_;
};

}  // namespace sf::server::testing
