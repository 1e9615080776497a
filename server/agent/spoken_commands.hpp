#pragma once
// Spoken commands for the voice tests and `safeflight bench voice`: what a
// user says to the corridor world, synthesized with espeak-ng (Debian), so
// that the offline recognizer is measured on audio, end to end.

#include "server/agent/transcriber.hpp"
#include "skills/script.hpp"

#include <string>
#include <vector>

namespace sf::server {

struct SpokenCommand {
  std::string text;
  bool flying = false;  ///< said to a hovering vehicle (else to a landed one)
};

/// 24 commands of the builtin interpreter's range (docs/interpreter.md).
const std::vector<SpokenCommand>& spokenCommands();

/// WAV bytes of `text` spoken by espeak-ng (voice en-us+klatt, 150 words per
/// minute, its 22.05 kHz output). Throws std::runtime_error when espeak-ng is
/// missing or fails.
std::string synthesizeSpeech(const std::string& text, const std::string& voice = "en-us+klatt",
                             int words_per_minute = 150);

/// One command through the recognizer: what was said, what was heard, and
/// whether the builtin interpreter makes the same script of both.
struct SpokenResult {
  std::string reference, transcript;
  WordErrors errors;
  bool intended = false;  ///< the transcript's script equals the reference's
  double audio_s = 0.0, transcription_ms = 0.0;
};

/// Synthesizes each command, transcribes it and interprets both texts for a
/// vehicle landed at `landed`, or hovering at `flying` when the command says so.
std::vector<SpokenResult> evaluateSpoken(
    Transcriber& transcriber, const skills::WorldInfo& world, const skills::VehicleSnapshot& landed,
    const skills::VehicleSnapshot& flying,
    const std::vector<SpokenCommand>& commands = spokenCommands());

}  // namespace sf::server
