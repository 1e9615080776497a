#pragma once
// The builtin provider: plain English to a skill script, offline and
// deterministic (docs/interpreter.md lists what it understands). Its words
// are skills/lexicon.json; its grammar is a table of short rules over them.
// It never guesses a motion: a request with any part it cannot read gets a
// helpful reply and no script.

#include "skills/script.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sf::skills {

struct Interpretation {
  bool understood = false;
  std::string reply;                     ///< what to tell the user
  std::optional<nlohmann::json> script;  ///< a validated script, when there is one
  bool stop = false;                     ///< the user asked to stop / cancel
  bool question = false;  ///< a question about the vehicle, answered in `reply` from its state
  std::string answer;     ///< "yes" or "no" when the whole request is one (to a question asked)
  /// Clauses left out because they did not fit the vehicle's state as the
  /// request unfolds: "a take-off while flying", "a landing on the ground".
  /// Typed, a slip; heard, more likely a mishearing (docs/voice.md).
  std::vector<std::string> left_out;
};

Interpretation interpret(std::string_view text, const WorldInfo& world,
                         const VehicleSnapshot& vehicle, const ScriptLimits& limits = {});

/// "take off to one and a half metres" → "take off to 1.5 m" (lower case,
/// numbers as digits, units normalized). Exposed for tests.
std::string normalizeRequest(std::string_view text);

}  // namespace sf::skills
