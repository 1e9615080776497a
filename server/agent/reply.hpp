#pragma once
// What a service answers: a JSON body and, when the request could not be
// done, a typed error. The services never choose an HTTP status; the routes
// (http_api.cpp) map the error code to one. The codes are the stable strings
// of docs/openapi.json.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

namespace sf::server {

enum class ErrorCode {
  kMalformedJson,           ///< the body is not JSON
  kInvalidRequest,          ///< JSON, but not what the route takes
  kPayloadTooLarge,         ///< a body or a text beyond its limit
  kInvalidAudio,            ///< not a WAV the transcriber can read
  kNotFound,                ///< no such mission
  kBusy,                    ///< a mission runs
  kWrongState,              ///< the vehicle cannot do it now
  kNotRunning,              ///< the mission is not running
  kValidationFailed,        ///< the script is invalid; nothing moved
  kLlmUnavailable,          ///< the language model failed or is silent
  kTranscriberUnavailable,  ///< voice is off or its service failed
};
/// The stable code: "malformed_json", "busy", ...
const char* to_string(ErrorCode c);

struct ApiReply {
  nlohmann::json body = nlohmann::json::object();
  std::optional<ErrorCode> error;  ///< set: body["error"] says what and why
  bool created = false;            ///< a new resource (a mission) was made
  bool ok() const { return !error; }
};

/// {"error": {"code", "message", "details"}}.
ApiReply errorReply(ErrorCode code, const std::string& message,
                    nlohmann::json details = nlohmann::json::array());

}  // namespace sf::server
