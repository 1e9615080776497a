#include "server/agent/confirmation.hpp"

#include "skills/interpreter.hpp"

#include <cstdio>
#include <functional>
#include <memory>
#include <optional>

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

std::string doubtOf(const Transcript& heard, const json& script, const VoiceConfig& config,
                    const std::vector<std::string>& left_out) {
  if (!movesTheVehicle(script)) return "";
  if (heard.confidence >= 0.0 && heard.confidence < config.confirm_below) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "I am not sure I heard you right (confidence %.2f)",
                  heard.confidence);
    return buf;
  }
  if (heard.snr_db < config.confirm_below_snr_db) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "it is noisy here (speech %.0f dB over the noise)",
                  heard.snr_db);
    return buf;
  }
  // Nobody asks a flying drone to take off, or a landed one to land: heard,
  // such a clause is likelier a mishearing ("... and land" heard as "... and
  // launch") than what was said.
  if (!left_out.empty()) return "part of it does not fit (" + left_out.front() + ")";
  const Alternative* a = closeAlternative(heard, config);
  if (!a) return "";
  // An alternative that is no sentence of the grammar ("go to the four") is
  // no question to put to a user: the word in doubt is.
  if (!a->sentence && !a->in_doubt.empty())
    return "I am not sure I heard \"" + a->in_doubt + "\" right";
  return "it may have been \"" + a->text + "\"";
}

const Alternative* closeAlternative(const Transcript& heard, const VoiceConfig& config) {
  const Alternative* best = nullptr;
  for (const auto& a : heard.alternatives)
    // A whole clause in another's place (nothing in doubt but the whole) is
    // held to its own margin.
    if (a.margin < (a.in_doubt.empty() ? config.clause_margin : config.alternative_margin) &&
        (!best || a.margin < best->margin))
      best = &a;
  return best;
}

AlternativeFilter meaningChanges(const skills::WorldInfo& world,
                                 const skills::VehicleSnapshot& vehicle) {
  // The heard text is the same for every alternative of one utterance.
  auto cache = std::make_shared<std::pair<std::string, std::optional<json>>>();
  return [world, vehicle, cache](const std::string& heard, const std::string& alternative) {
    if (cache->first != heard || !cache->second) {
      const auto in = skills::interpret(heard, world, vehicle);
      cache->first = heard;
      cache->second = in.script ? *in.script : json();
    }
    const json& mine = *cache->second;
    const auto other = skills::interpret(alternative, world, vehicle);
    // A stop is said on purpose and heard anywhere in a request; one that only
    // sounds near ("fly to the start" / "... stop") is not asked about.
    if (other.stop) return false;
    if (!other.script || *other.script == mine) return false;
    return movesTheVehicle(*other.script) || (!mine.is_null() && movesTheVehicle(mine));
  };
}

}  // namespace sf::server
