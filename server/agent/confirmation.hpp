#pragma once
// When a voice request's motion is asked about before it flies (docs/voice.md):
// a transcript heard with less confidence than configured, or with a close
// alternative that would fly otherwise and fits the audio nearly as well.

#include "server/agent/config.hpp"
#include "server/agent/transcriber.hpp"
#include "skills/skill_library.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace sf::server {

/// Whether the script moves (or turns) the vehicle: count, detect and report do not.
bool movesTheVehicle(const nlohmann::json& script);

/// Why `script`, made from `heard.text`, should be confirmed first; "" when
/// it need not (it does not move the vehicle, or it was heard surely enough,
/// or the transcriber gives no confidence, no part of what was heard was left
/// out as not fitting the vehicle's state (`left_out`, the builtin
/// interpreter's Interpretation::left_out for heard.text), and no close
/// alternative that means another motion fits within voice.alternative_margin
/// or, a whole clause of another kind, voice.clause_margin).
std::string doubtOf(const Transcript& heard, const nlohmann::json& script,
                    const VoiceConfig& config, const std::vector<std::string>& left_out = {});

/// The closest alternative within voice.alternative_margin (a whole clause of
/// another kind: voice.clause_margin), or nullptr.
const Alternative* closeAlternative(const Transcript& heard, const VoiceConfig& config);

/// The alternatives worth decoding: those the builtin interpreter reads as a
/// different script that moves the vehicle (or a stop), for this vehicle.
AlternativeFilter meaningChanges(const skills::WorldInfo& world,
                                 const skills::VehicleSnapshot& vehicle);

}  // namespace sf::server
