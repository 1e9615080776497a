#pragma once
// Decoding of request bodies and parameters, apart from the HTTP library so
// that tests and the fuzzers call exactly what the server runs: each function
// returns the decoded value or the error reply (status, stable code, message,
// details) the client gets, and never throws on any input.

#include "server/agent/config.hpp"
#include "server/agent/reply.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <variant>

namespace sf::server {

/// A JSON object with only `allowed` keys, at most `limit` bytes.
std::variant<nlohmann::json, ApiReply> decodeJsonObject(std::string_view body, std::size_t limit,
                                                        std::initializer_list<const char*> allowed);

/// POST /api/v1/chat: {"text": "..."}, non-blank and within the text limit.
std::variant<std::string, ApiReply> decodeChatRequest(std::string_view body,
                                                      const LimitsConfig& limits);

/// POST /api/v1/missions: {"script": {...}} within the body and script limits
/// (the script itself is validated by the executor's rules, not here).
std::variant<nlohmann::json, ApiReply> decodeMissionRequest(std::string_view body,
                                                            const LimitsConfig& limits);

/// Last-Event-ID (or ?last_event_id=): a non-negative whole number.
std::variant<std::int64_t, ApiReply> decodeLastEventId(const std::string& text);

}  // namespace sf::server
