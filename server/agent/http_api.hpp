#pragma once
// The REST API and the event stream over cpp-httplib (docs/api.md,
// docs/openapi.json): authentication, body limits, JSON errors with stable
// codes, and Server-Sent Events with ids, resume and a cap on clients.

#include "server/agent/agent.hpp"

#include <atomic>
#include <memory>
#include <string>
#include <vector>

namespace httplib {
class Server;
}

namespace sf::server {

/// The HTTP status the routes send for a service's error (docs/openapi.json).
int httpStatus(ErrorCode c);

struct Route {
  const char* method;
  const char* path;  ///< as in the OpenAPI file: /api/v1/missions/{id}
};

class HttpApi {
 public:
  HttpApi(Agent& agent, const ServerConfig& config);
  ~HttpApi();

  /// Binds to the configured host and port (port 0: any free port); returns
  /// the port, or -1 when it cannot listen.
  int bind();
  /// Serves until stop(); returns false when it could not.
  bool listen();
  /// Ends listen() and every open event stream.
  void stop();

  int sseClients() const { return sse_clients_->load(); }
  /// Every route served, for the OpenAPI file's test.
  static const std::vector<Route>& routes();

 private:
  void registerRoutes();
  Agent& agent_;
  ServerConfig config_;
  std::unique_ptr<httplib::Server> server_;
  std::shared_ptr<std::atomic<int>> sse_clients_ = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<std::atomic<bool>> stopping_ = std::make_shared<std::atomic<bool>>(false);
};

/// The OpenAPI description (docs/openapi.json, compiled in).
const std::string& openApiJson();

/// Compares secrets in time independent of where they differ.
bool constantTimeEquals(const std::string& a, const std::string& b);

}  // namespace sf::server
