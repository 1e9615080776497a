#pragma once
// Spoken commands for the voice tests and `safeflight bench voice`: what a
// user says to the corridor world, synthesized with espeak-ng (Debian), so
// that the offline recognizer is measured on audio, end to end.

#include "server/agent/transcriber.hpp"
#include "skills/interpreter.hpp"
#include "skills/script.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace sf::server {

struct SpokenCommand {
  std::string text;
  bool flying = false;  ///< said to a hovering vehicle (else to a landed one)
};

/// 24 commands of the builtin interpreter's range (docs/interpreter.md).
const std::vector<SpokenCommand>& spokenCommands();
/// 60: the 24, and 36 more of the interpreter's range, for the varied bench.
const std::vector<SpokenCommand>& variedSpokenCommands();

/// How the commands are spoken: an espeak-ng voice, a rate, and white noise
/// added at a signal-to-noise ratio (none when snr_db is +inf).
struct SpeechCondition {
  std::string voice = "en-us+klatt";
  int words_per_minute = 150;
  double snr_db = std::numeric_limits<double>::infinity();
  std::uint64_t seed = 1;  ///< of the noise
  bool prepare = true;     ///< trimAndNormalize() before the recognizer, as the server does
};

/// White Gaussian noise at `snr_db` relative to the signal's power (its
/// voiced part: samples above 1 % of full scale), deterministic for a seed.
void addNoise(Audio& audio, double snr_db, std::uint64_t seed);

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
  bool intended = false;       ///< sameOutcome() of the reference and the transcript
  std::string doubt;           ///< why the server would ask before flying it ("" = it would not)
  std::string doubt_in_quiet;  ///< the same with the noise not measured (no ask for the noise)
  std::vector<Alternative> alternatives;  ///< the close ones the transcriber compared
  /// Flown without asking, and it moves the vehicle otherwise than what was said.
  bool wrong_motion = false;
  bool heard_moves = false;  ///< what was heard makes a script that moves the vehicle
  double audio_s = 0.0, transcription_ms = 0.0;
  double snr_db = 0.0;  ///< the speech over the noise as measured (Audio::snr_db)
};

/// Whether what was heard comes to what was said: the same script, or both
/// understood, neither with a script (nor a stop or a question), and refused
/// in the same words ("move right two meters" beside the corridor's wall).
bool sameOutcome(const skills::Interpretation& said, const skills::Interpretation& heard);

/// Synthesizes each command, transcribes it and interprets both texts for a
/// vehicle landed at `landed`, or hovering at `flying` when the command says so.
std::vector<SpokenResult> evaluateSpoken(
    Transcriber& transcriber, const skills::WorldInfo& world, const skills::VehicleSnapshot& landed,
    const skills::VehicleSnapshot& flying,
    const std::vector<SpokenCommand>& commands = spokenCommands(),
    const SpeechCondition& condition = {}, const VoiceConfig& voice = {});

}  // namespace sf::server
