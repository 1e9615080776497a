// `safeflight bench voice`: the offline recognizer on spoken commands
// synthesized with espeak-ng: word error rate, the share that gave the
// intended script, and transcription time per second of audio.

#include "app/benchmarks/benchmarks.hpp"
#include "app/cli.hpp"
#include "app/paths.hpp"
#include "bench/stats.hpp"
#include "server/agent/spoken_commands.hpp"
#include "sim/scenario.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

namespace sf::app {

int voiceBench(const Args& args) {
  cli::ArgParser p("safeflight bench voice [--scenario FILE] [--json]",
                   "The offline recognizer (pocketsphinx with the command grammar) on 24 spoken\n"
                   "commands synthesized with espeak-ng (voice en-us+klatt, 150 wpm): word error\n"
                   "rate, the share whose transcript gives the intended script, and the time to\n"
                   "transcribe a second of audio. Deterministic.");
  p.option("scenario", "FILE", "scenario JSON file (its landmarks shape the grammar)",
           "scenarios/corridor.json")
      .flag("json", "print the result as one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const sim::Scenario scenario = sim::loadScenario(paths::resolve(p.get("scenario")));
  const skills::WorldInfo world = skills::worldInfo(vehicle::siteOf(scenario));
  server::VoiceConfig vc;
  auto transcriber = server::makePocketsphinx(vc, world);
  skills::VehicleSnapshot landed, flying;
  landed.position_m = scenario.start.position_m;
  landed.position_m.z() = 0.0;
  landed.home_m = landed.position_m;
  flying = landed;
  flying.flying = true;
  flying.position_m = Eigen::Vector3d(5.0, 0.0, 1.2);  // mid-corridor, room for every move
  const auto results = server::evaluateSpoken(*transcriber, world, landed, flying);

  server::WordErrors total;
  int intended = 0, exact = 0;
  double audio_s = 0.0, ms = 0.0;
  std::vector<double> per_second;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : results) {
    total += r.errors;
    intended += r.intended;
    exact += r.transcript == r.reference;
    audio_s += r.audio_s;
    ms += r.transcription_ms;
    per_second.push_back(r.transcription_ms / r.audio_s);
    rows.push_back({{"said", r.reference},
                    {"heard", r.transcript},
                    {"wer", r.errors.rate()},
                    {"intended_script", r.intended},
                    {"audio_s", r.audio_s},
                    {"transcription_ms", r.transcription_ms}});
  }
  const double n = static_cast<double>(results.size());
  if (p.has("json")) {
    std::cout << nlohmann::json{{"benchmark", "voice"},
                                {"commands", results.size()},
                                {"word_error_rate", total.rate()},
                                {"substitutions", total.substitutions},
                                {"deletions", total.deletions},
                                {"insertions", total.insertions},
                                {"reference_words", total.reference_words},
                                {"exact_transcripts", exact},
                                {"intended_scripts", intended},
                                {"ms_per_audio_second", ms / audio_s},
                                {"ms_per_audio_second_median", bench::quantile(per_second, 0.5)},
                                {"results", rows}}
                     .dump(2)
              << "\n";
    return 0;
  }
  std::printf("%-58s %-58s %5s %s\n", "said", "heard", "WER", "script");
  for (const auto& r : results)
    std::printf("%-58s %-58s %5.2f %s\n", r.reference.c_str(), r.transcript.c_str(),
                r.errors.rate(), r.intended ? "intended" : "DIFFERENT");
  std::printf(
      "\n%zu commands, %d words: word error rate %.3f (%d substitutions, %d deletions, %d "
      "insertions)\n",
      results.size(), total.reference_words, total.rate(), total.substitutions, total.deletions,
      total.insertions);
  std::printf("transcripts exactly as said: %d of %zu; intended script: %d of %zu (%.0f %%)\n",
              exact, results.size(), intended, results.size(), 100.0 * intended / n);
  std::printf("transcription: %.1f ms per second of audio (median %.1f), %.1f s of audio in all\n",
              ms / audio_s, bench::quantile(per_second, 0.5), audio_s);
  return 0;
}

}  // namespace sf::app
