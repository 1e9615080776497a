#pragma once
// A small HTTP client over libcurl for the LLM providers: one POST with a JSON
// body, bounded in time, thread-safe (no signals), never verbose (headers hold
// the API key).

#include <string>
#include <vector>

namespace sf::server {

/// libcurl's global setup, once per process (every libcurl user calls it first).
void curlGlobalInit();

struct HttpResult {
  long status = 0;  ///< 0 when no response came
  std::string body;
  std::string error;  ///< curl's reason when no response came
  bool timed_out = false;
};

HttpResult httpPostJson(const std::string& url, const std::string& body,
                        const std::vector<std::string>& headers, double timeout_s,
                        double connect_timeout_s, std::size_t max_response_bytes = 8 << 20);

}  // namespace sf::server
