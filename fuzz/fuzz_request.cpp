// The server's request decoding: any bytes as a chat body, a mission body, a
// Last-Event-ID and a config file. Each gives a value or an error reply with a
// typed code that the routes send as a 4xx (never an exception); a decoded mission goes on to the
// validator, as it does in the server.
#include "fuzz/fuzz_world.hpp"
#include "server/agent/config.hpp"
#include "server/agent/http_api.hpp"
#include "server/agent/requests.hpp"

#include <cstdint>

namespace {
void checkError(const sf::server::ApiReply& r) {
  if (!r.error) sf::fuzz::broken("a decoding error without an error code");
  const int status = sf::server::httpStatus(*r.error);
  if (status < 400 || status > 499) sf::fuzz::broken("a decoding error is not a 4xx");
  const auto& e = r.body["error"];
  if (e.value("code", "") != sf::server::to_string(*r.error))
    sf::fuzz::broken("the body's code is not the reply's error");
  if (!e.is_object() || !e["code"].is_string() || !e["message"].is_string())
    sf::fuzz::broken("an error reply without code and message");
  (void)r.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sf;
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  server::LimitsConfig limits;
  limits.max_body_bytes = 16 * 1024;
  limits.max_text_chars = 500;

  auto chat = server::decodeChatRequest(body, limits);
  if (auto* e = std::get_if<server::ApiReply>(&chat)) {
    checkError(*e);
  } else {
    const std::string& t = std::get<std::string>(chat);
    if (t.size() > limits.max_text_chars) fuzz::broken("chat text over the limit");
  }

  auto mission = server::decodeMissionRequest(body, limits);
  if (auto* e = std::get_if<server::ApiReply>(&mission)) {
    checkError(*e);
  } else {
    const auto r = skills::validateScript(std::get<nlohmann::json>(mission), fuzz::world(),
                                          fuzz::vehicle(false), limits.script);
    fuzz::checkValidated(r, limits.script);
  }

  auto id = server::decodeLastEventId(std::string(body.substr(0, 64)));
  if (auto* e = std::get_if<server::ApiReply>(&id)) {
    checkError(*e);
  } else if (std::get<std::int64_t>(id) < 0) {
    fuzz::broken("a negative event id");
  }

  const nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (!j.is_discarded()) {
    server::ServerConfig c;
    try {
      server::applyConfigJson(c, j, "fuzz");
    } catch (const server::ConfigError&) {
    }
  }
  return 0;
}
