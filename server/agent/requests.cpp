#include "server/agent/requests.hpp"

namespace sf::server {

using nlohmann::json;

std::variant<json, ApiReply> decodeJsonObject(std::string_view body, std::size_t limit,
                                              std::initializer_list<const char*> allowed) {
  if (body.size() > limit)
    return errorReply(
        ErrorCode::kPayloadTooLarge,
        "the request body is larger than the server's limit (" + std::to_string(limit) + " bytes)");
  if (body.empty())
    return errorReply(ErrorCode::kMalformedJson, "the body must be a JSON object; it is empty");
  json j;
  try {
    j = json::parse(body);
  } catch (const json::parse_error& e) {
    return errorReply(ErrorCode::kMalformedJson,
                      "the body is not valid JSON (at byte " + std::to_string(e.byte) + ")");
  } catch (const json::exception&) {
    // Valid syntax nlohmann cannot hold, such as a number beyond double's range.
    return errorReply(ErrorCode::kMalformedJson, "the body holds a number out of range");
  }
  if (!j.is_object())
    return errorReply(ErrorCode::kInvalidRequest, "the body must be a JSON object");
  json unknown = json::array();
  for (const auto& [k, v] : j.items()) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (!ok) unknown.push_back({{"path", "/" + k}, {"message", "is not a known field"}});
  }
  if (!unknown.empty()) {
    std::string known;
    for (const char* a : allowed) known += (known.empty() ? "" : ", ") + std::string(a);
    return errorReply(ErrorCode::kInvalidRequest, "unknown field(s); this request takes: " + known,
                      unknown);
  }
  return j;
}

std::variant<std::string, ApiReply> decodeChatRequest(std::string_view body,
                                                      const LimitsConfig& limits) {
  auto decoded = decodeJsonObject(body, limits.max_body_bytes, {"text"});
  if (auto* e = std::get_if<ApiReply>(&decoded)) return *e;
  const json& j = std::get<json>(decoded);
  if (!j.contains("text") || !j["text"].is_string())
    return errorReply(
        ErrorCode::kInvalidRequest, "\"text\" must be a string",
        json::array({{{"path", "/text"}, {"message", "is required and must be a string"}}}));
  std::string text = j["text"].get<std::string>();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    return errorReply(ErrorCode::kInvalidRequest,
                      "\"text\" is empty: say what the drone should do");
  if (text.size() > limits.max_text_chars)
    return errorReply(
        ErrorCode::kInvalidRequest,
        "\"text\" is longer than " + std::to_string(limits.max_text_chars) + " characters");
  return text;
}

std::variant<json, ApiReply> decodeMissionRequest(std::string_view body,
                                                  const LimitsConfig& limits) {
  auto decoded = decodeJsonObject(body, limits.max_body_bytes, {"script"});
  if (auto* e = std::get_if<ApiReply>(&decoded)) return *e;
  json& j = std::get<json>(decoded);
  if (!j.contains("script") || !j["script"].is_object())
    return errorReply(
        ErrorCode::kInvalidRequest, "\"script\" must be a skill script object",
        json::array({{{"path", "/script"}, {"message", "is required and must be an object"}}}));
  json script = std::move(j["script"]);
  if (script.dump(-1, ' ', false, json::error_handler_t::replace).size() > limits.script.max_bytes)
    return errorReply(
        ErrorCode::kPayloadTooLarge,
        "the script is larger than " + std::to_string(limits.script.max_bytes) + " bytes");
  return script;
}

std::variant<std::int64_t, ApiReply> decodeLastEventId(const std::string& text) {
  auto bad = [&] {
    std::string shown = text.substr(0, 40);
    return errorReply(ErrorCode::kInvalidRequest,
                      "Last-Event-ID must be a non-negative whole number (got \"" +
                          json(shown).dump(-1, ' ', false, json::error_handler_t::replace) + "\")");
  };
  if (text.empty() || text.size() > 18) return bad();
  std::int64_t v = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return bad();
    v = v * 10 + (c - '0');
  }
  return v;
}

}  // namespace sf::server
