#include "server/agent/http_api.hpp"
#include "server/agent/requests.hpp"

#include "server/agent/log.hpp"

#include <httplib.h>

#include <chrono>
#include <cstdio>

#include <sys/resource.h>
#include <unistd.h>

namespace sf::server {

using httplib::Request;
using httplib::Response;
using nlohmann::json;

/// The HTTP status of a service's error (docs/openapi.json lists each).
int httpStatus(ErrorCode c) {
  switch (c) {
    case ErrorCode::kMalformedJson:
    case ErrorCode::kInvalidRequest:
    case ErrorCode::kInvalidAudio:
      return 400;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kBusy:
    case ErrorCode::kWrongState:
    case ErrorCode::kNotRunning:
      return 409;
    case ErrorCode::kPayloadTooLarge:
      return 413;
    case ErrorCode::kValidationFailed:
      return 422;
    case ErrorCode::kLlmUnavailable:
    case ErrorCode::kTranscriberUnavailable:
      return 503;
  }
  return 500;
}

namespace {

constexpr auto kTelemetryPeriod = std::chrono::milliseconds(200);
constexpr auto kKeepAlivePeriod = std::chrono::seconds(5);  // also finds vanished clients

void sendJson(Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

/// A service's answer: its error's status, 201 for what it created, else 200.
void send(Response& res, const ApiReply& r) {
  sendJson(res, r.error ? httpStatus(*r.error) : r.created ? 201 : 200, r.body);
}

/// An error of the HTTP layer itself (authentication, limits, routing).
void sendError(Response& res, int status, const std::string& code, const std::string& message,
               json details = json::array()) {
  sendJson(res, status,
           {{"error", {{"code", code}, {"message", message}, {"details", std::move(details)}}}});
}

/// httplib's pool, with its workers below the flight loop's priority: on a
/// busy machine the vehicle's cycle comes before answering requests.
class NicedPool : public httplib::TaskQueue {
 public:
  explicit NicedPool(std::size_t n) : pool_(n) {}
  void enqueue(std::function<void()> fn) override {
    pool_.enqueue([fn = std::move(fn)] {
      thread_local const bool niced = [] {
        // Raising one's own niceness needs no privilege; failing is harmless.
        return ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kWorkerNice) == 0;
      }();
      (void)niced;
      fn();
    });
  }
  void shutdown() override { pool_.shutdown(); }

 private:
  static constexpr int kWorkerNice = 10;
  httplib::ThreadPool pool_;
};

/// What an error the HTTP layer answers before any route ran says.
std::string layerErrorMessage(const httplib::Request& req, int status) {
  switch (status) {
    case 404:
      return "no route " + req.method + " " + req.path;
    case 413:
      // The HTTP layer holds a form-encoded body (curl's default for
      // --data-binary) to 8 KiB, whatever the server's own limits.
      if (req.get_header_value("Content-Type").rfind("application/x-www-form-urlencoded", 0) == 0)
        return "a body sent as application/x-www-form-urlencoded is held to 8 KiB: send JSON as "
               "'Content-Type: application/json', audio as 'Content-Type: audio/wav' or as a "
               "multipart form's \"file\"";
      return "the request body is larger than the server's limit";
    case 400:
      return "the request could not be read";
    default:
      return "HTTP " + std::to_string(status);
  }
}

const char* defaultCode(int status) {
  switch (status) {
    case 400:
      return "bad_request";
    case 401:
      return "unauthenticated";
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
    case 408:
      return "timeout";
    case 413:
      return "payload_too_large";
    case 414:
      return "uri_too_long";
    case 416:
      return "range_not_satisfiable";
    case 503:
      return "unavailable";
    default:
      return status >= 500 ? "internal" : "bad_request";
  }
}

}  // namespace

bool constantTimeEquals(const std::string& a, const std::string& b) {
  // Every byte of the longer string is looked at, whatever matches.
  const std::size_t n = std::max(a.size(), b.size());
  unsigned diff = static_cast<unsigned>(a.size() ^ b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

const std::vector<Route>& HttpApi::routes() {
  static const std::vector<Route> r = {
      {"GET", "/"},
      {"GET", "/healthz"},
      {"GET", "/api/v1/openapi.json"},
      {"GET", "/api/v1/state"},
      {"GET", "/api/v1/world"},
      {"GET", "/api/v1/map"},
      {"GET", "/api/v1/skills"},
      {"POST", "/api/v1/chat"},
      {"POST", "/api/v1/voice"},
      {"POST", "/api/v1/missions"},
      {"GET", "/api/v1/missions"},
      {"GET", "/api/v1/missions/{id}"},
      {"POST", "/api/v1/missions/{id}/cancel"},
      {"POST", "/api/v1/estop"},
      {"GET", "/api/v1/events"},
  };
  return r;
}

HttpApi::HttpApi(Agent& agent, const ServerConfig& config)
    : agent_(agent), config_(config), server_(std::make_unique<httplib::Server>()) {
  // Each event stream holds a worker while open: room for all of them and for
  // the requests that come meanwhile.
  const std::size_t workers = static_cast<std::size_t>(config_.limits.max_sse_clients) + 8;
  server_->new_task_queue = [workers] { return new NicedPool(workers); };
  // Small JSON answers go out at once (no Nagle delay behind a delayed ACK).
  server_->set_tcp_nodelay(true);
  // The largest body any route takes (audio); JSON routes check their own limit.
  server_->set_payload_max_length(
      std::max(config_.limits.max_body_bytes, config_.voice.max_audio_bytes));
  server_->set_keep_alive_timeout(5);
  // Many requests per connection: reconnecting after every five (httplib's
  // default) overflows its short listen backlog under load, and a dropped SYN
  // costs a client a whole second.
  server_->set_keep_alive_max_count(1000);
  server_->set_read_timeout(10, 0);
  server_->set_write_timeout(10, 0);
  registerRoutes();
}

HttpApi::~HttpApi() {
  stop();
}

int HttpApi::bind() {
  if (config_.port == 0) return server_->bind_to_any_port(config_.host);
  return server_->bind_to_port(config_.host, config_.port) ? config_.port : -1;
}

bool HttpApi::listen() {
  return server_->listen_after_bind();
}

void HttpApi::stop() {
  stopping_->store(true);
  if (server_) server_->stop();
}

void HttpApi::registerRoutes() {
  httplib::Server& s = *server_;

  s.set_pre_routing_handler([this](const Request& req, Response& res) {
    // The page's own files hold no data: a browser loads them, then asks for
    // the token and sends it with every API call.
    const bool page_file = req.method == "GET" && req.path.rfind("/api/", 0) != 0;
    if (config_.token.empty() || req.path == "/healthz" || page_file)
      return httplib::Server::HandlerResponse::Unhandled;
    std::string given;
    const std::string auth = req.get_header_value("Authorization");
    if (auth.rfind("Bearer ", 0) == 0)
      given = auth.substr(7);
    else if (req.has_param("access_token"))  // EventSource cannot set headers
      given = req.get_param_value("access_token");
    if (!given.empty() && constantTimeEquals(given, config_.token))
      return httplib::Server::HandlerResponse::Unhandled;
    res.set_header("WWW-Authenticate", "Bearer realm=\"safeflight\"");
    sendError(res, 401, "unauthenticated",
              given.empty() ? "this server needs a bearer token: send 'Authorization: Bearer TOKEN'"
                            : "the bearer token is not valid");
    return httplib::Server::HandlerResponse::Handled;
  });

  s.set_error_handler(httplib::Server::HandlerWithResponse(
      [](const Request& req, Response& res) -> httplib::Server::HandlerResponse {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        sendError(res, res.status, defaultCode(res.status), layerErrorMessage(req, res.status));
        return httplib::Server::HandlerResponse::Handled;
      }));

  s.set_exception_handler([](const Request& req, Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    log("error: " + req.method + " " + req.path + ": " + what);
    sendError(res, 500, "internal", "the server failed on this request; it was not carried out");
  });

  s.set_logger([](const Request& req, const Response& res) {
    // The path without its query (which may hold an access token).
    log(req.method + " " + req.path + " " + std::to_string(res.status));
  });

  if (!config_.web_dir.empty() && !s.set_mount_point("/", config_.web_dir))
    log("no web page: " + config_.web_dir + " is not a folder");
  s.set_file_extension_and_mimetype_mapping("js", "text/javascript; charset=utf-8");
  s.set_file_extension_and_mimetype_mapping("html", "text/html; charset=utf-8");
  s.set_file_extension_and_mimetype_mapping("css", "text/css; charset=utf-8");

  s.Get("/healthz", [this](const Request&, Response& res) {
    sendJson(res, 200, {{"status", "ok"}, {"provider", agent_.providerName()}});
  });

  s.Get("/api/v1/openapi.json",
        [](const Request&, Response& res) { res.set_content(openApiJson(), "application/json"); });

  s.Get("/api/v1/state",
        [this](const Request&, Response& res) { sendJson(res, 200, agent_.state()); });
  s.Get("/api/v1/world",
        [this](const Request&, Response& res) { sendJson(res, 200, agent_.world()); });
  s.Get("/api/v1/map", [this](const Request&, Response& res) { sendJson(res, 200, agent_.map()); });
  s.Get("/api/v1/skills",
        [this](const Request&, Response& res) { sendJson(res, 200, agent_.skills()); });

  s.Post("/api/v1/chat", [this](const Request& req, Response& res) {
    auto text = decodeChatRequest(req.body, config_.limits);
    if (auto* e = std::get_if<ApiReply>(&text)) return send(res, *e);
    send(res, agent_.chat(std::get<std::string>(text)));
  });

  s.Post("/api/v1/missions", [this](const Request& req, Response& res) {
    auto script = decodeMissionRequest(req.body, config_.limits);
    if (auto* e = std::get_if<ApiReply>(&script)) return send(res, *e);
    send(res, agent_.submitMission(std::get<json>(script)));
  });

  // Audio: a WAV body, or multipart/form-data with the WAV as `file`.
  s.Post("/api/v1/voice", [this](const Request& req, Response& res) {
    std::string_view wav = req.body;
    std::string part;  // get_file_value() returns a copy: keep it alive
    if (req.is_multipart_form_data()) {
      if (!req.has_file("file")) {
        sendError(res, 400, "invalid_request", "the multipart form has no \"file\" part");
        return;
      }
      part = req.get_file_value("file").content;
      wav = part;
    }
    if (wav.size() > config_.voice.max_audio_bytes) {
      sendError(
          res, 413, "payload_too_large",
          "the audio is larger than " + std::to_string(config_.voice.max_audio_bytes) + " bytes");
      return;
    }
    send(res, agent_.voice(wav));
  });

  s.Get("/api/v1/missions",
        [this](const Request&, Response& res) { send(res, agent_.missions()); });
  s.Get(R"(/api/v1/missions/([A-Za-z0-9_.-]{1,64}))",
        [this](const Request& req, Response& res) { send(res, agent_.mission(req.matches[1])); });
  // Cancel and the emergency stop take no body. They are content-reader
  // routes so that a POST without Content-Length (`curl -X POST`) is not
  // refused for its missing body: the emergency stop is never refused.
  s.Post(R"(/api/v1/missions/([A-Za-z0-9_.-]{1,64})/cancel)",
         [this](const Request& req, Response& res, const httplib::ContentReader&) {
           send(res, agent_.cancelMission(req.matches[1]));
         });
  s.Post("/api/v1/estop", [this](const Request&, Response& res, const httplib::ContentReader&) {
    send(res, agent_.emergencyStop());
  });

  s.Get("/api/v1/events", [this](const Request& req, Response& res) {
    // Resume point: the Last-Event-ID header (EventSource sends it when it
    // reconnects), else ?last_event_id=N; none means new events only.
    std::string resume = req.get_header_value("Last-Event-ID");
    if (resume.empty() && req.has_param("last_event_id"))
      resume = req.get_param_value("last_event_id");
    std::int64_t after = agent_.hub().lastId();
    if (!resume.empty()) {
      auto id = decodeLastEventId(resume);
      if (auto* e = std::get_if<ApiReply>(&id)) return send(res, *e);
      after = std::get<std::int64_t>(id);
    }
    const bool telemetry = req.get_param_value("telemetry") != "0";
    const int cap = config_.limits.max_sse_clients;
    if (sse_clients_->fetch_add(1) >= cap) {
      sse_clients_->fetch_sub(1);
      res.set_header("Retry-After", "5");
      sendError(res, 503, "too_many_clients",
                "the server already streams to " + std::to_string(cap) +
                    " clients (its limit); try again later");
      return;
    }
    // Held by the stream's provider: the count drops when httplib lets go of
    // it, whether the stream ended or the client vanished.
    std::shared_ptr<void> slot(nullptr, [count = sse_clients_](void*) { count->fetch_sub(1); });
    struct Stream {
      std::int64_t after = 0;
      bool started = false;
      std::chrono::steady_clock::time_point last_write, last_telemetry;
    };
    auto st = std::make_shared<Stream>();
    st->after = after;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream", [this, st, slot, telemetry](std::size_t, httplib::DataSink& sink) {
          using clock = std::chrono::steady_clock;
          auto write = [&](const std::string& frame) {
            if (!sink.write(frame.data(), frame.size())) return false;
            st->last_write = clock::now();
            return true;
          };
          if (!st->started) {
            st->started = true;
            const std::int64_t last = agent_.hub().lastId();
            if (!write("retry: 2000\n: connected; last event id " + std::to_string(last) + "\n\n"))
              return false;
            if (st->after > last) {
              // An id from before a restart, or made up: say so, go on from now.
              const json lost = {{"type", "events_lost"},
                                 {"message", "event " + std::to_string(st->after) +
                                                 " is newer than this server's last event " +
                                                 std::to_string(last) + "; continuing from there"}};
              if (!write("event: events_lost\ndata: " + lost.dump() + "\n\n")) return false;
              st->after = last;
            }
          }
          if (stopping_->load()) {
            sink.done();
            return true;
          }
          const auto batch = agent_.hub().waitAfter(st->after, kTelemetryPeriod);
          if (batch.closed) {
            sink.done();
            return true;
          }
          if (batch.gap) {
            const json lost = {{"type", "events_lost"},
                               {"message", "some events after " + std::to_string(st->after) +
                                               " are no longer kept; GET /api/v1/missions/{id} "
                                               "has every event of a mission"}};
            if (!write("event: events_lost\ndata: " + lost.dump() + "\n\n")) return false;
          }
          for (const auto& e : batch.events) {
            if (!write("id: " + std::to_string(e.id) + "\ndata: " + e.data + "\n\n")) return false;
            st->after = e.id;
          }
          const auto now = clock::now();
          if (telemetry && now - st->last_telemetry >= kTelemetryPeriod) {
            st->last_telemetry = now;
            if (!write("event: telemetry\ndata: " + agent_.telemetry().dump() + "\n\n"))
              return false;
          } else if (now - st->last_write >= kKeepAlivePeriod) {
            if (!write(": keep-alive\n\n")) return false;
          }
          return true;
        });
  });
}

}  // namespace sf::server
