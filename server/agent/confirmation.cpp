#include "server/agent/confirmation.hpp"

#include <cstdio>
#include <functional>

namespace sf::server {

using nlohmann::json;

bool movesTheVehicle(const json& script) {
  const std::function<bool(const json&)> any = [&](const json& steps) {
    for (const auto& s : steps) {
      if (s.contains("steps") && any(s["steps"])) return true;
      const std::string k = s.value("skill", "");
      if (!k.empty() && k != "count" && k != "detect" && k != "report") return true;
    }
    return false;
  };
  return script.contains("steps") && any(script["steps"]);
}

std::string doubtOf(const Transcript& heard, const json& script, const VoiceConfig& config) {
  if (!movesTheVehicle(script)) return "";
  if (heard.confidence >= 0.0 && heard.confidence < config.confirm_below) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "I am not sure I heard you right (confidence %.2f)",
                  heard.confidence);
    return buf;
  }
  return "";
}

}  // namespace sf::server
