#include "server/agent/spoken_commands.hpp"

#include "server/agent/confirmation.hpp"
#include "skills/interpreter.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sf::server {

const std::vector<SpokenCommand>& spokenCommands() {
  static const std::vector<SpokenCommand> list = {
      {"take off"},
      {"take off and land"},
      {"take off to one point five meters"},
      {"take off to two meters and fly to the end of the corridor"},
      {"take off and fly to the end of the corridor"},
      {"fly to the end of the corridor", true},
      {"go to the middle of the corridor", true},
      {"fly to the start", true},
      {"turn left ninety degrees", true},
      {"turn right forty five degrees", true},
      {"turn around", true},
      {"come back and land", true},
      {"return home", true},
      {"go forward three meters", true},
      {"go back two meters", true},
      {"move left one meter", true},
      {"go up one meter", true},
      {"climb half a meter", true},
      {"hover for ten seconds", true},
      {"how many people can you see", true},
      {"what do you see", true},
      {"look around", true},
      {"scan", true},
      {"land", true},
  };
  return list;
}

const std::vector<SpokenCommand>& variedSpokenCommands() {
  static const std::vector<SpokenCommand> list = [] {
    std::vector<SpokenCommand> l = spokenCommands();
    const std::vector<SpokenCommand> more = {
        {"lift off"},
        {"launch"},
        {"take off to one meter"},
        {"take off and go to the start"},
        {"take off and go to the middle of the corridor"},
        {"take off and hover for five seconds"},
        {"take off to two meters and land"},
        {"take off and scan"},
        {"touch down", true},
        {"set down", true},
        {"come down", true},
        {"go home", true},
        {"come home", true},
        {"fly to the middle of the corridor", true},
        {"head to the end of the corridor", true},
        {"go to the end of the corridor slowly", true},
        {"go to the start", true},
        {"go forward two meters", true},
        {"go forward one and a half meters", true},
        {"move right two meters", true},
        {"go left half a meter", true},
        {"move back one meter", true},
        {"go down half a meter", true},
        {"climb one meter", true},
        {"descend half a meter", true},
        {"turn right", true},
        {"turn left", true},
        {"rotate ninety degrees clockwise", true},
        {"turn left thirty degrees", true},
        {"hover", true},
        {"hover for five seconds", true},
        {"wait for three seconds", true},
        {"have a look around", true},
        {"how many people are there", true},
        {"go forward two meters and turn left", true},
        {"fly to the middle of the corridor and land", true},
    };
    l.insert(l.end(), more.begin(), more.end());
    return l;
  }();
  return list;
}

void addNoise(Audio& audio, double snr_db, std::uint64_t seed) {
  if (!std::isfinite(snr_db) || audio.samples.empty()) return;
  double power = 0.0;
  std::size_t n = 0;
  for (const std::int16_t s : audio.samples)
    if (std::abs(s) > 327) {
      power += static_cast<double>(s) * s;
      ++n;
    }
  if (n == 0) return;
  const double sigma = std::sqrt(power / static_cast<double>(n) / std::pow(10.0, snr_db / 10.0));
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (std::int16_t& s : audio.samples)
    s = static_cast<std::int16_t>(std::clamp(s + noise(rng), -32768.0, 32767.0));
}

std::string synthesizeSpeech(const std::string& text, const std::string& voice, int wpm) {
  namespace fs = std::filesystem;
  static int counter = 0;
  const fs::path dir = fs::temp_directory_path();
  const std::string stem =
      "safeflight_speech_" + std::to_string(::getpid()) + "_" + std::to_string(++counter);
  const fs::path txt = dir / (stem + ".txt"), wav = dir / (stem + ".wav");
  {
    std::ofstream out(txt);
    out << text << "\n";
  }
  // Only our own paths and constants reach the shell; the text is in the file.
  const std::string cmd = "espeak-ng -v " + voice + " -s " + std::to_string(wpm) + " -f '" +
                          txt.string() + "' -w '" + wav.string() + "' 2>/dev/null";
  const int rc = std::system(cmd.c_str());
  std::error_code ec;
  fs::remove(txt, ec);
  if (rc != 0) {
    fs::remove(wav, ec);
    throw std::runtime_error(
        "espeak-ng failed (is it installed? scripts/install-deps.sh installs it)");
  }
  std::ifstream in(wav, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  fs::remove(wav, ec);
  return s.str();
}

bool sameOutcome(const skills::Interpretation& said, const skills::Interpretation& heard) {
  if (said.script) return heard.script && *said.script == *heard.script;
  return said.understood && heard.understood && !heard.script && !said.stop && !heard.stop &&
         !said.question && !heard.question && said.reply == heard.reply;
}

std::vector<SpokenResult> evaluateSpoken(Transcriber& transcriber, const skills::WorldInfo& world,
                                         const skills::VehicleSnapshot& landed,
                                         const skills::VehicleSnapshot& flying,
                                         const std::vector<SpokenCommand>& commands,
                                         const SpeechCondition& condition,
                                         const VoiceConfig& voice) {
  std::vector<SpokenResult> out;
  std::uint64_t k = 0;
  for (const auto& cmd : commands) {
    SpokenResult r;
    r.reference = cmd.text;
    Audio audio =
        decodeWav(synthesizeSpeech(cmd.text, condition.voice, condition.words_per_minute));
    addNoise(audio, condition.snr_db, condition.seed * 1000003u + k++);
    r.audio_s = audio.seconds();
    if (condition.prepare) trimAndNormalize(audio);
    const auto& v = cmd.flying ? flying : landed;
    const auto t0 = std::chrono::steady_clock::now();
    Transcript heard = transcriber.hear(audio, meaningChanges(world, v));
    heard.snr_db = audio.snr_db;
    r.snr_db = audio.snr_db;
    r.transcription_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    r.transcript = heard.text;
    r.errors = wordErrors(cmd.text, r.transcript);
    r.alternatives = heard.alternatives;
    const auto want = skills::interpret(cmd.text, world, v);
    const auto got = skills::interpret(r.transcript, world, v);
    r.intended = sameOutcome(want, got);
    if (got.script) {
      r.doubt = doubtOf(heard, *got.script, voice, got.left_out);
      Transcript quiet = heard;
      quiet.snr_db = std::numeric_limits<double>::infinity();
      r.doubt_in_quiet = doubtOf(quiet, *got.script, voice, got.left_out);
    }
    // What would fly without a question, and is not what was said: a stop
    // heard for a motion only stops (safe), a refusal moves nothing.
    r.heard_moves = got.script && movesTheVehicle(*got.script);
    r.wrong_motion = r.heard_moves && r.doubt.empty() && !r.intended;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace sf::server
