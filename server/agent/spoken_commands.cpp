#include "server/agent/spoken_commands.hpp"

#include "skills/interpreter.hpp"

#include <unistd.h>

#include <chrono>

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

std::vector<SpokenResult> evaluateSpoken(Transcriber& transcriber, const skills::WorldInfo& world,
                                         const skills::VehicleSnapshot& landed,
                                         const skills::VehicleSnapshot& flying,
                                         const std::vector<SpokenCommand>& commands) {
  std::vector<SpokenResult> out;
  for (const auto& cmd : commands) {
    SpokenResult r;
    r.reference = cmd.text;
    const Audio audio = decodeWav(synthesizeSpeech(cmd.text));
    r.audio_s = audio.seconds();
    const auto t0 = std::chrono::steady_clock::now();
    r.transcript = transcriber.transcribe(audio);
    r.transcription_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    r.errors = wordErrors(cmd.text, r.transcript);
    const auto& v = cmd.flying ? flying : landed;
    const auto want = skills::interpret(cmd.text, world, v);
    const auto got = skills::interpret(r.transcript, world, v);
    r.intended = want.script && got.script && *want.script == *got.script;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace sf::server
