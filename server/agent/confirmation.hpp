#pragma once
// When a voice request's motion is asked about before it flies (docs/voice.md):
// a transcript heard with less confidence than configured.

#include "server/agent/config.hpp"
#include "server/agent/transcriber.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace sf::server {

/// Whether the script moves (or turns) the vehicle: count, detect and report do not.
bool movesTheVehicle(const nlohmann::json& script);

/// Why `script`, made from `heard.text`, should be confirmed first; "" when
/// it need not (it does not move the vehicle, or it was heard surely enough,
/// or the transcriber gives no confidence).
std::string doubtOf(const Transcript& heard, const nlohmann::json& script,
                    const VoiceConfig& config);

}  // namespace sf::server
