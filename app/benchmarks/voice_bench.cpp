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

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace sf::app {

namespace {

/// The world the commands are said in, the recognizer with its grammar, and
/// the vehicle they are said to: landed at the start, or hovering mid-corridor
/// (room for every move).
struct Listener {
  skills::WorldInfo world;
  server::VoiceConfig config;
  std::unique_ptr<server::Transcriber> transcriber;
  skills::VehicleSnapshot landed, flying;
  Listener(const std::string& scenario_file, const std::string& decoder_options,
           const std::string& confirm_below_snr, const std::string& warps) {
    const sim::Scenario scenario = sim::loadScenario(paths::resolve(scenario_file));
    world = skills::worldInfo(vehicle::siteOf(scenario));
    if (!decoder_options.empty()) config.pocketsphinx_options = decoder_options;
    if (!confirm_below_snr.empty()) config.confirm_below_snr_db = std::stod(confirm_below_snr);
    if (!warps.empty()) {
      config.vtln_warps.clear();
      std::istringstream in(warps);
      for (std::string w; std::getline(in, w, ',');) config.vtln_warps.push_back(std::stod(w));
    }
    transcriber = server::makePocketsphinx(config, world);
    landed.position_m = scenario.start.position_m;
    landed.position_m.z() = 0.0;
    landed.home_m = landed.position_m;
    flying = landed;
    flying.flying = true;
    flying.position_m = Eigen::Vector3d(5.0, 0.0, 1.2);
  }
};

nlohmann::json alternativesJson(const server::SpokenResult& r) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& a : r.alternatives)
    out.push_back({{"text", a.text},
                   {"margin", a.margin},
                   {"in_doubt", a.in_doubt},
                   {"sentence", a.sentence}});
  return out;
}

int variedVoiceBench(const Listener& l, bool as_json, const std::string& utterances_file,
                     const std::string& only_voices) {
  std::set<std::string> only;  // empty: all
  {
    std::istringstream in(only_voices);
    for (std::string v; std::getline(in, v, ',');)
      if (!v.empty()) only.insert(v);
  }
  std::ofstream utterances;
  if (!utterances_file.empty()) {
    utterances.open(utterances_file);
    if (!utterances) throw std::runtime_error("cannot write " + utterances_file);
  }
  const auto& [world, vc, transcriber, landed, flying] = l;
  const char* voices[] = {"en-us+klatt", "en-us", "en-gb", "en-gb-x-rp", "en+m3", "en+f3"};
  for (const std::string& v : only)
    if (std::none_of(std::begin(voices), std::end(voices), [&](const char* x) { return v == x; }))
      throw std::runtime_error("--voices: " + v + " is not one of the varied set's voices");
  const int rates[] = {130, 175};
  const double snrs[] = {std::numeric_limits<double>::infinity(), 20.0, 10.0};
  const auto& commands = server::variedSpokenCommands();
  nlohmann::json rows = nlohmann::json::array();
  struct Sum {
    int n = 0, intended_unasked = 0, asked = 0, intended = 0, asked_intended = 0, wrong = 0;
    server::WordErrors errors;
  };
  std::map<std::string, Sum> by_noise;
  double audio_s = 0.0, ms = 0.0;
  if (!as_json)
    std::printf("%-12s %4s %6s %6s %9s %7s %9s %6s\n", "voice", "wpm", "SNR", "WER", "intended",
                "asked", "asked/ok", "wrong");
  std::uint64_t seed = 1;
  for (const char* voice : voices)
    for (int rate : rates)
      for (double snr : snrs) {
        // The same seed for a condition whichever voices are run.
        server::SpeechCondition c{voice, rate, snr, seed++};
        if (!only.empty() && !only.count(voice)) continue;
        const auto res =
            server::evaluateSpoken(*transcriber, world, landed, flying, commands, c, vc);
        Sum s;
        for (const auto& r : res) {
          ++s.n;
          s.errors += r.errors;
          s.intended += r.intended;
          s.asked += !r.doubt.empty();
          s.asked_intended += r.intended && !r.doubt.empty();
          s.intended_unasked += r.intended && r.doubt.empty();
          s.wrong += r.wrong_motion;
          audio_s += r.audio_s;
          ms += r.transcription_ms;
          if (utterances)
            utterances << nlohmann::json{{"voice", voice},
                                         {"wpm", rate},
                                         {"snr_db", std::isfinite(snr) ? nlohmann::json(snr)
                                                                       : nlohmann::json()},
                                         {"said", r.reference},
                                         {"heard", r.transcript},
                                         {"intended_script", r.intended},
                                         {"asks", r.doubt},
                                         {"asks_in_quiet", r.doubt_in_quiet},
                                         {"wrong_motion", r.wrong_motion},
                                         {"heard_moves", r.heard_moves},
                                         {"measured_snr_db", std::isfinite(r.snr_db)
                                                                 ? nlohmann::json(r.snr_db)
                                                                 : nlohmann::json()},
                                         {"alternatives", alternativesJson(r)}}
                              .dump()
                       << "\n";
          if (r.wrong_motion && !as_json)
            std::printf("    wrong motion: said \"%s\", heard \"%s\"\n", r.reference.c_str(),
                        r.transcript.c_str());
        }
        const std::string noise = std::isfinite(snr) ? std::to_string(int(snr)) + " dB" : "clean";
        Sum& t = by_noise[noise];
        t.n += s.n;
        t.errors += s.errors;
        t.intended += s.intended;
        t.asked += s.asked;
        t.asked_intended += s.asked_intended;
        t.intended_unasked += s.intended_unasked;
        t.wrong += s.wrong;
        rows.push_back({{"voice", voice},
                        {"wpm", rate},
                        {"noise", noise},
                        {"commands", s.n},
                        {"word_error_rate", s.errors.rate()},
                        {"intended_without_asking", s.intended_unasked},
                        {"asked", s.asked},
                        {"asked_of_intended", s.asked_intended},
                        {"intended", s.intended},
                        {"wrong_motions", s.wrong}});
        if (!as_json) {
          std::printf("%-12s %4d %6s %6.3f %8.0f%% %6.0f%% %8.0f%% %6d\n", voice, rate,
                      noise.c_str(), s.errors.rate(), 100.0 * s.intended_unasked / s.n,
                      100.0 * s.asked / s.n, 100.0 * s.asked_intended / std::max(1, s.intended),
                      s.wrong);
          std::fflush(stdout);
        }
      }
  nlohmann::json totals = nlohmann::json::object();
  for (const auto& [noise, t] : by_noise)
    totals[noise] = {
        {"commands", t.n},
        {"word_error_rate", t.errors.rate()},
        {"intended_without_asking", static_cast<double>(t.intended_unasked) / t.n},
        {"asked_of_intended", static_cast<double>(t.asked_intended) / std::max(1, t.intended)},
        {"wrong_motions", t.wrong}};
  if (as_json) {
    std::cout << nlohmann::json{{"benchmark", "voice_varied"},
                                {"conditions", rows},
                                {"by_noise", totals},
                                {"ms_per_audio_second", ms / audio_s}}
                     .dump(2)
              << "\n";
    return 0;
  }
  std::printf("\n%-6s %8s %6s %24s %18s %6s\n", "noise", "commands", "WER",
              "intended without asking", "asked of intended", "wrong");
  for (const char* noise : {"clean", "20 dB", "10 dB"}) {
    const Sum& t = by_noise[noise];
    std::printf("%-6s %8d %6.3f %23.1f%% %17.1f%% %6d\n", noise, t.n, t.errors.rate(),
                100.0 * t.intended_unasked / std::max(1, t.n),
                100.0 * t.asked_intended / std::max(1, t.intended), t.wrong);
  }
  std::printf("transcription: %.1f ms per second of audio, %.0f s of audio in all\n", ms / audio_s,
              audio_s);
  return 0;
}

}  // namespace

int voiceBench(const Args& args) {
  cli::ArgParser p("safeflight bench voice [--scenario FILE] [--json]",
                   "The offline recognizer (pocketsphinx with the command grammar) on 24 spoken\n"
                   "commands synthesized with espeak-ng (voice en-us+klatt, 150 wpm): word error\n"
                   "rate, the share whose transcript gives the intended script, and the time to\n"
                   "transcribe a second of audio. Deterministic.");
  p.option("scenario", "FILE", "scenario JSON file (its landmarks shape the grammar)",
           "scenarios/corridor.json")
      .option("voice", "NAME", "espeak-ng voice", "en-us+klatt")
      .option("rate", "WPM", "speaking rate, words per minute", "150")
      .option("snr", "DB", "white noise at this signal-to-noise ratio (default none)", "")
      .option("decoder-options", "OPTIONS",
              "pocketsphinx options in place of voice.pocketsphinx_options (for tuning)", "")
      .option("confirm-below-snr", "DB",
              "in place of voice.confirm_below_snr_db (-100: never ask for the noise)", "")
      .option("warps", "W1,W2,...", "in place of voice.vtln_warps (for tuning)", "")
      .flag("raw", "give the recognizer the audio as it is (no trimming, no level)")
      .flag("varied",
            "60 commands x 6 voices x 2 rates x clean, 20 dB and 10 dB: a table per condition")
      .option("voices", "V1,V2,...", "with --varied: only these of its voices (default all six)",
              "")
      .option("utterances", "FILE",
              "with --varied: every utterance (said, heard, asked, alternatives) as JSON lines", "")
      .flag("json", "print the result as one JSON object on stdout");
  if (!p.parse(args, std::cout)) return 0;
  const Listener l(p.get("scenario"), p.get("decoder-options"), p.get("confirm-below-snr"),
                   p.get("warps"));
  if (p.has("varied"))
    return variedVoiceBench(l, p.has("json"), p.get("utterances"), p.get("voices"));
  const auto& [world, vc, transcriber, landed, flying] = l;
  server::SpeechCondition cond;
  cond.voice = p.get("voice");
  cond.words_per_minute = std::stoi(p.get("rate"));
  if (!p.get("snr").empty()) cond.snr_db = std::stod(p.get("snr"));
  cond.prepare = !p.has("raw");
  const auto results = server::evaluateSpoken(*transcriber, world, landed, flying,
                                              server::spokenCommands(), cond, vc);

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
                    {"wrong_motion", r.wrong_motion},
                    {"asks", r.doubt},
                    {"alternatives", alternativesJson(r)},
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
    std::printf("%-58s %-58s %5.2f %s%s\n", r.reference.c_str(), r.transcript.c_str(),
                r.errors.rate(), r.intended ? "intended" : "DIFFERENT",
                !r.doubt.empty() ? " (asks)"
                : r.wrong_motion ? " WRONG MOTION"
                                 : "");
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
