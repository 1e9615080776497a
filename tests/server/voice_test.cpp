// Voice: WAV decoding and resampling, word error rate, the command grammar,
// spoken commands (espeak-ng -> pocketsphinx -> transcript -> script), the
// whisper path against a mock transcription server, and bad audio over HTTP.

#include "server/agent/confirmation.hpp"
#include "server/agent/spoken_commands.hpp"
#include "server/agent/transcriber.hpp"
#include "server_fixture.hpp"
#include "skills/interpreter.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>

namespace sf::server::testing {
namespace {

std::vector<std::int16_t> sine(double hz, int rate, double seconds, double amp = 0.5) {
  std::vector<std::int16_t> s(static_cast<std::size_t>(rate * seconds));
  for (std::size_t i = 0; i < s.size(); ++i)
    s[i] = static_cast<std::int16_t>(std::lround(amp * 32767 * std::sin(2 * M_PI * hz * i / rate)));
  return s;
}

double frequency(const std::vector<std::int16_t>& s, int rate) {
  int crossings = 0;
  for (std::size_t i = 1; i < s.size(); ++i) crossings += (s[i - 1] < 0) != (s[i] < 0);
  return crossings / 2.0 / (static_cast<double>(s.size()) / rate);
}

// One second of quiet tone between two of near silence: cut to the tone and
// 0.24 s either side, and brought to half of full scale.
TEST(Audio, TrimmingKeepsTheWordsAndNormalizesTheLevel) {
  Audio a;
  a.rate_hz = 16000;
  std::mt19937 rng(3);
  std::normal_distribution<double> hiss(0.0, 20.0);
  for (int i = 0; i < 16000; ++i) a.samples.push_back(static_cast<std::int16_t>(hiss(rng)));
  for (const auto s : sine(300, 16000, 1.0, 0.05)) a.samples.push_back(s);
  for (int i = 0; i < 32000; ++i) a.samples.push_back(static_cast<std::int16_t>(hiss(rng)));
  trimAndNormalize(a);
  EXPECT_NEAR(a.seconds(), 1.0 + 2 * 0.24, 0.03);
  int peak = 0;
  for (const auto s : a.samples) peak = std::max(peak, std::abs(static_cast<int>(s)));
  EXPECT_NEAR(peak, 16384, 600);
  // Too short to judge: left as it is.
  Audio tiny;
  tiny.samples = sine(300, 16000, 0.1, 0.05);
  const auto before = tiny.samples;
  trimAndNormalize(tiny);
  EXPECT_EQ(tiny.samples, before);
}

// A tone in steady noise, as words in a noisy room: the speech's level over
// the noise is measured as it was made; over exact silence there is no noise.
TEST(Audio, TheSpeechIsMeasuredOverTheNoiseUnderIt) {
  for (const double snr : {5.0, 10.0, 20.0, 30.0}) {
    const double amp = 0.1, rms = amp * 32767 / std::sqrt(2.0);
    std::mt19937 rng(7);
    std::normal_distribution<double> hiss(0.0, rms / std::pow(10.0, snr / 20.0));
    Audio a;
    a.rate_hz = 16000;
    auto noisy = [&](std::int16_t s) {
      return static_cast<std::int16_t>(std::clamp(s + hiss(rng), -32768.0, 32767.0));
    };
    for (int i = 0; i < 16000; ++i) a.samples.push_back(noisy(0));
    for (const auto s : sine(300, 16000, 1.5, amp)) a.samples.push_back(noisy(s));
    for (int i = 0; i < 16000; ++i) a.samples.push_back(noisy(0));
    trimAndNormalize(a);
    EXPECT_NEAR(a.snr_db, snr, 1.0) << snr;
  }
  Audio clean;
  clean.samples.assign(16000, 0);
  for (const auto s : sine(300, 16000, 1.0, 0.5)) clean.samples.push_back(s);
  clean.samples.insert(clean.samples.end(), 16000, 0);
  trimAndNormalize(clean);
  EXPECT_TRUE(std::isinf(clean.snr_db));
}

// Digital silence (exact zeros, as a synthesizer or a muted input gives) gets
// the faint noise floor every microphone has, the same for the same audio.
TEST(Audio, DigitalSilenceGetsAFaintDeterministicNoiseFloor) {
  Audio a;
  a.rate_hz = 16000;
  a.samples.assign(16000, 0);
  for (const auto s : sine(300, 16000, 1.0, 0.5)) a.samples.push_back(s);
  a.samples.insert(a.samples.end(), 16000, 0);
  Audio b = a;
  trimAndNormalize(a);
  trimAndNormalize(b);
  EXPECT_EQ(a.samples, b.samples);
  // The first 0.2 s are what was silence: noise of about 30 (of 32768), mean 0.
  double sum = 0.0, sq = 0.0;
  const int n = 3200;
  for (int i = 0; i < n; ++i) {
    sum += a.samples[static_cast<std::size_t>(i)];
    sq += static_cast<double>(a.samples[static_cast<std::size_t>(i)]) *
          a.samples[static_cast<std::size_t>(i)];
  }
  EXPECT_NEAR(sum / n, 0.0, 3.0);
  EXPECT_NEAR(std::sqrt(sq / n), 30.0, 4.0);
}

TEST(Audio, ResamplingKeepsPitchAndLevel) {
  for (int rate : {8000, 22050, 44100, 48000}) {
    const Audio a = decodeWav(encodeWav(sine(440, rate, 1.0), rate));
    EXPECT_EQ(a.rate_hz, 16000);
    EXPECT_EQ(a.source_rate_hz, rate);
    EXPECT_NEAR(a.seconds(), 1.0, 0.001);
    EXPECT_NEAR(frequency(a.samples, 16000), 440.0, 2.0) << rate;
    int peak = 0;
    for (std::size_t i = 200; i + 200 < a.samples.size(); ++i)
      peak = std::max(peak, std::abs(int{a.samples[i]}));
    EXPECT_NEAR(peak, 16384, 300) << rate;
  }
  // Above the new Nyquist (8 kHz) is filtered out, not folded back.
  const Audio high = decodeWav(encodeWav(sine(10000, 44100, 0.5), 44100));
  int peak = 0;
  for (std::size_t i = 200; i + 200 < high.samples.size(); ++i)
    peak = std::max(peak, std::abs(int{high.samples[i]}));
  EXPECT_LT(peak, 1000);
}

/// A WAV header + data for other sample formats, written by hand.
std::string wav(int format, int channels, int rate, int bits, const std::string& data) {
  std::string o = "RIFF";
  auto p32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>(v >> (8 * i)));
  };
  auto p16 = [&](std::uint16_t v) {
    o.push_back(static_cast<char>(v));
    o.push_back(static_cast<char>(v >> 8));
  };
  p32(static_cast<std::uint32_t>(36 + data.size()));
  o += "WAVEfmt ";
  p32(16);
  p16(static_cast<std::uint16_t>(format));
  p16(static_cast<std::uint16_t>(channels));
  p32(static_cast<std::uint32_t>(rate));
  p32(static_cast<std::uint32_t>(rate * channels * bits / 8));
  p16(static_cast<std::uint16_t>(channels * bits / 8));
  p16(static_cast<std::uint16_t>(bits));
  o += "data";
  p32(static_cast<std::uint32_t>(data.size()));
  return o + data;
}

TEST(Audio, ReadsEveryPcmLayoutAndMixesChannels) {
  // Stereo 16-bit with opposite channels mixes to silence; float and 8-bit read.
  std::string stereo;
  for (int i = 0; i < 1600; ++i) {
    const auto v = static_cast<std::int16_t>(i % 2 ? 8000 : -8000);
    const auto w = static_cast<std::int16_t>(-v);
    stereo.append(reinterpret_cast<const char*>(&v), 2)
        .append(reinterpret_cast<const char*>(&w), 2);
  }
  const Audio mixed = decodeWav(wav(1, 2, 16000, 16, stereo));
  EXPECT_EQ(mixed.source_channels, 2);
  ASSERT_EQ(mixed.samples.size(), 1600u);
  EXPECT_EQ(std::count(mixed.samples.begin(), mixed.samples.end(), 0), 1600);
  std::string floats;
  for (int i = 0; i < 1600; ++i) {
    const float f = 0.25f;
    floats.append(reinterpret_cast<const char*>(&f), 4);
  }
  EXPECT_NEAR(decodeWav(wav(3, 1, 16000, 32, floats)).samples[800], 8192, 2);
  EXPECT_NEAR(decodeWav(wav(1, 1, 16000, 8, std::string(1600, static_cast<char>(192)))).samples[5],
              16384, 200);
}

TEST(Audio, BadAudioIsRefusedWithAReason) {
  auto reason = [](const std::string& bytes, double max_s = 30) {
    try {
      decodeWav(bytes, max_s);
    } catch (const AudioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(reason(""), "the audio is empty");
  EXPECT_NE(reason("OggS....not a wav").find("not a WAV file"), std::string::npos);
  EXPECT_NE(reason(wav(85, 1, 16000, 16, std::string(100, '\0'))).find("compressed"),
            std::string::npos);
  EXPECT_NE(reason(wav(1, 1, 16000, 16, "")).find("no samples"), std::string::npos);
  EXPECT_NE(reason(encodeWav(sine(440, 16000, 3.0), 16000), 2.0).find("3.0 s long"),
            std::string::npos);
  EXPECT_NE(reason(encodeWav(sine(440, 16000, 1.0), 16000).substr(0, 20)).find("format chunk"),
            std::string::npos);
}

TEST(WordErrorRate, CountsEditsLikeABruteForceAlignment) {
  EXPECT_EQ(wordErrors("take off and land", "take off and land").rate(), 0.0);
  const auto e = wordErrors("go forward three meters", "go forwards three meters please");
  EXPECT_EQ(e.substitutions, 1);
  EXPECT_EQ(e.insertions, 1);
  EXPECT_EQ(e.deletions, 0);
  EXPECT_DOUBLE_EQ(e.rate(), 0.5);
  EXPECT_EQ(wordErrors("come back and land", "land").deletions, 3);
  EXPECT_EQ(wordErrors("Take OFF, now!", "take off now").rate(), 0.0);  // case and punctuation
}

skills::WorldInfo corridorWorld() {
  return skills::worldInfo(
      vehicle::siteOf(sim::loadScenario(kSource + "/scenarios/corridor.json")));
}

TEST(CommandGrammar, UsesOnlyDictionaryWordsAndTheWorldsPlaces) {
  std::set<std::string> dict;
  std::ifstream in(VoiceConfig{}.dictionary);
  ASSERT_TRUE(in) << "pocketsphinx-en-us is not installed";
  for (std::string line; std::getline(in, line);)
    dict.insert(line.substr(0, line.find_first_of(" (")));
  const std::string g =
      commandGrammar(corridorWorld(), [&](const std::string& w) { return dict.count(w) > 0; });
  EXPECT_NE(g.find("end of [the] corridor"), std::string::npos);
  EXPECT_NE(g.find("middle of [the] corridor"), std::string::npos);
  // Every plain word of the grammar is one the recognizer can say.
  std::string plain;
  for (char c : g.substr(g.find("public")))
    plain.push_back(std::isalpha(static_cast<unsigned char>(c)) || c == '<' || c == '>' ||
                            c == ' ' || c == '\n'
                        ? c
                        : ' ');
  std::istringstream words(plain);
  for (std::string w; words >> w;) {
    if (w.find('<') == std::string::npos && w != "public" && w != "NULL") {
      EXPECT_TRUE(dict.count(w)) << w;
    }
  }
  // A word the dictionary lacks drops its alternative instead of breaking the grammar.
  const std::string partial = commandGrammar(
      corridorWorld(), [&](const std::string& w) { return w != "corridor" && dict.count(w); });
  EXPECT_EQ(partial.find("corridor"), std::string::npos);
}

// The grammar as the decoder reads it, checked on every word sequence of up
// to four words over a small grammar's vocabulary against a regular
// expression written from the same grammar by hand.
TEST(CommandGrammar, TellsItsSentencesFromEveryOtherWordSequence) {
  const std::string g =
      "#JSGF V1.0;\ngrammar t;\npublic <s> = <a> ( [and] <a> )*;\n"
      "<a> = /3/ land [now] | /1/ go (left | right) [<n>];\n<n> = one | two | <NULL>;\n";
  const std::vector<std::pair<std::string, char>> vocabulary = {
      {"land", 'L'},  {"now", 'n'}, {"go", 'G'},  {"left", 'l'},
      {"right", 'r'}, {"one", '1'}, {"two", '2'}, {"and", '&'}};
  const std::regex sentence("(Ln?|G[lr][12]?)(&?(Ln?|G[lr][12]?))*");
  int accepted = 0, total = 0;
  std::vector<std::size_t> pick;
  for (std::size_t length = 0; length <= 4; ++length) {
    pick.assign(length, 0);
    for (;;) {
      std::string text, letters;
      for (const std::size_t k : pick) {
        text += (text.empty() ? "" : " ") + vocabulary[k].first;
        letters += vocabulary[k].second;
      }
      const bool expected = std::regex_match(letters, sentence);
      EXPECT_EQ(grammarAccepts(g, text), expected) << '"' << text << '"';
      accepted += expected;
      ++total;
      std::size_t i = 0;  // the next sequence, as an odometer
      while (i < length && ++pick[i] == vocabulary.size()) pick[i++] = 0;
      if (i == length) break;
    }
  }
  EXPECT_EQ(total, 1 + 8 + 64 + 512 + 4096);
  EXPECT_GT(accepted, 50);  // the check is not all "no"
  // The command grammar: what is said, and near misses that are not sentences.
  const std::string commands =
      commandGrammar(corridorWorld(), [](const std::string&) { return true; });
  for (const char* yes :
       {"take off and land", "turn right forty five degrees", "hover for ten seconds",
        "take off to two meters then fly to the end of "
        "the corridor",
        "go left half a meter"})
    EXPECT_TRUE(grammarAccepts(commands, yes)) << yes;
  for (const char* no : {"take off and and", "turn right fourteen five degrees",
                         "hover for ten seven", "fly a half a meter", "take off and", ""})
    EXPECT_FALSE(grammarAccepts(commands, no)) << no;
  EXPECT_THROW(grammarAccepts("#JSGF V1.0;\ngrammar t;\npublic <s> = (land;\n", "land"),
               TranscriberError);
}

// A command that cannot be flown where the vehicle is, heard right, gets the
// refusal it would have got typed: that is what was meant to happen. Heard as
// another refusal, another script or a stop, it is not.
TEST(SpokenCommands, ARefusalHeardRightIsTheOutcomeMeant) {
  const auto world = corridorWorld();
  skills::VehicleSnapshot flying;
  flying.flying = true;
  flying.position_m = Eigen::Vector3d(5, 0, 1.2);
  flying.home_m = Eigen::Vector3d(0.5, 0, 0);
  auto at = [&](const char* text) { return skills::interpret(text, world, flying); };
  const auto said = at("move right two meters");  // to y = -2: past the corridor's wall
  ASSERT_FALSE(said.script);
  ASSERT_TRUE(said.understood);
  EXPECT_TRUE(sameOutcome(said, at("move right two meters")));
  EXPECT_TRUE(sameOutcome(said, at("move right two meter")));
  EXPECT_FALSE(sameOutcome(said, at("move left two meters")));  // refused otherwise
  EXPECT_FALSE(sameOutcome(said, at("move right one meter")));  // flies
  EXPECT_FALSE(sameOutcome(said, at("stop")));
  EXPECT_FALSE(sameOutcome(said, at("where are you")));
  // A script still needs the same script.
  EXPECT_TRUE(sameOutcome(at("move right one meter"), at("move right one meter")));
  EXPECT_FALSE(sameOutcome(at("move right one meter"), at("move right two meters")));
}

// Measured figures are `safeflight bench voice`'s; this holds the recognizer
// to a floor so that a regression (grammar, options, resampling) shows.
TEST(SpokenCommands, MostSynthesizedCommandsGiveTheIntendedScript) {
  const auto world = corridorWorld();
  auto ps = makePocketsphinx(VoiceConfig{}, world);
  skills::VehicleSnapshot landed, flying;
  landed.position_m = Eigen::Vector3d(0.5, 0, 0);
  landed.home_m = landed.position_m;
  flying = landed;
  flying.flying = true;
  flying.position_m = Eigen::Vector3d(5, 0, 1.2);
  // Every command means a script when heard right.
  for (const auto& c : spokenCommands())
    EXPECT_TRUE(skills::interpret(c.text, world, c.flying ? flying : landed).script) << c.text;
  const auto results = evaluateSpoken(*ps, world, landed, flying);
  ASSERT_GE(results.size(), 20u);
  WordErrors total;
  int intended = 0;
  for (const auto& r : results) {
    total += r.errors;
    intended += r.intended;
  }
  // Measured (deterministic): WER 0.037, 24 of 24 intended (docs/voice.md); the
  // margins are two more word errors and two more wrong scripts.
  EXPECT_LE(total.rate(), 0.056);
  EXPECT_GE(intended, 22) << "of " << results.size();
  // Deterministic: the same audio gives the same words.
  const auto again = evaluateSpoken(*ps, world, landed, flying, {spokenCommands()[4]});
  EXPECT_EQ(again[0].transcript, results[4].transcript);
}

// espeak-ng, like many speakers, says "corridor" with a full "-dor"; the
// dictionary has only the reduced "-der", and the decoder used to hear the
// rest as "abort" ("fly to the end of the corridor abort": a stop).
TEST(SpokenCommands, APlaceSaidWithAFullEndingIsHeardWithoutAStop) {
  const auto world = corridorWorld();
  auto ps = makePocketsphinx(VoiceConfig{}, world);
  skills::VehicleSnapshot flying;
  flying.flying = true;
  flying.position_m = Eigen::Vector3d(5, 0, 1.2);
  flying.home_m = Eigen::Vector3d(0.5, 0, 0);
  const std::vector<SpokenCommand> commands = {{"fly to the end of the corridor", true},
                                               {"go to the middle of the corridor", true}};
  for (const char* voice : {"en-us", "en-us+klatt", "en-gb"}) {
    SpeechCondition condition;
    condition.voice = voice;
    for (const auto& r : evaluateSpoken(*ps, world, flying, flying, commands, condition)) {
      EXPECT_EQ(r.transcript.find("abort"), std::string::npos) << voice << ": " << r.transcript;
      EXPECT_TRUE(r.intended) << voice << ": " << r.reference << " heard " << r.transcript;
    }
  }
}

// The close alternatives are decoded from the utterance's senone scores,
// written once per utterance to a directory of the transcriber's own: the
// same audio gives the same alternatives and margins whatever was heard
// before it (and after the directory was cleaned away), no score file
// outlives its utterance, and the directory goes with the transcriber.
TEST(SpokenCommands, AlternativesAreScoredOncePerUtteranceAndLeaveNothingBehind) {
  const auto world = corridorWorld();
  const std::filesystem::path tmp =
      std::filesystem::temp_directory_path() / ("sf-voice-test-" + std::to_string(::getpid()));
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp);
  const char* was = std::getenv("TMPDIR");
  const std::string before = was ? was : "";
  ::setenv("TMPDIR", tmp.c_str(), 1);
  auto entries = [](const std::filesystem::path& dir) {
    std::vector<std::filesystem::path> out;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
      out.push_back(e.path());
    return out;
  };
  {
    auto ps = makePocketsphinx(VoiceConfig{}, world);
    auto say = [](const char* text) {
      Audio a = decodeWav(synthesizeSpeech(text));
      trimAndNormalize(a);
      return a;
    };
    const Audio turn = say("turn right forty five degrees"), up = say("take off to two meters");
    const Transcript first =
        ps->hear(turn, [](const std::string&, const std::string&) { return true; });
    ps->hear(up, [](const std::string&, const std::string&) { return true; });
    const Transcript again =
        ps->hear(turn, [](const std::string&, const std::string&) { return true; });
    ASSERT_FALSE(first.alternatives.empty()) << first.text;
    ASSERT_EQ(again.alternatives.size(), first.alternatives.size());
    for (std::size_t k = 0; k < first.alternatives.size(); ++k) {
      EXPECT_EQ(again.alternatives[k].text, first.alternatives[k].text);
      EXPECT_EQ(again.alternatives[k].margin, first.alternatives[k].margin);
    }
    // Only the transcriber's directories, no file left between utterances.
    const auto left = entries(tmp);
    EXPECT_FALSE(left.empty());
    for (const auto& e : left) EXPECT_TRUE(std::filesystem::is_directory(e)) << e;
    // A cleaner of old temporary files took them: heard the same.
    for (const auto& e : std::filesystem::directory_iterator(tmp))
      std::filesystem::remove_all(e.path());
    const Transcript after =
        ps->hear(turn, [](const std::string&, const std::string&) { return true; });
    ASSERT_EQ(after.alternatives.size(), first.alternatives.size());
    for (std::size_t k = 0; k < first.alternatives.size(); ++k)
      EXPECT_EQ(after.alternatives[k].margin, first.alternatives[k].margin);
  }
  EXPECT_TRUE(entries(tmp).empty());
  if (was)
    ::setenv("TMPDIR", before.c_str(), 1);
  else
    ::unsetenv("TMPDIR");
  std::filesystem::remove_all(tmp);
}

// A whole clause heard in another's place ("return home" heard as "wait and go
// home", "hover" as "land": the varied set's wrong motions): each utterance is
// decoded again as one clause of another kind that moves (as one clause of any
// kind that moves, when more than one was heard), and that rival, when it
// reaches the end of the audio at all, is an alternative with no one word in
// doubt, its margin per frame of the words it does not share.
TEST(SpokenCommands, AWholeClauseIsWeighedAgainstClausesOfOtherKinds) {
  const auto world = corridorWorld();
  auto ps = makePocketsphinx(VoiceConfig{}, world);
  const auto every = [](const std::string&, const std::string&) { return true; };
  auto say = [](const char* text, const char* voice = "en-us+klatt", int wpm = 150) {
    Audio a = decodeWav(synthesizeSpeech(text, voice, wpm));
    trimAndNormalize(a);
    return a;
  };
  auto wholeClause = [](const Transcript& t) {
    return std::find_if(t.alternatives.begin(), t.alternatives.end(),
                        [](const Alternative& a) { return a.in_doubt.empty(); });
  };
  int rivals = 0;
  for (const char* said :
       {"come down", "look around", "scan", "hover", "land", "return home",
        "take off to two meters and land", "go forward two meters and turn left"}) {
    const Transcript t = ps->hear(say(said), every);
    const auto whole = wholeClause(t);
    if (whole == t.alternatives.end()) continue;  // none near enough to reach the end
    ++rivals;
    EXPECT_NE(whole->text, t.text);
    EXPECT_TRUE(whole->sentence) << whole->text;
    // Heard as said, the words said fit the audio better than the other kinds' best.
    if (t.text == said) {
      EXPECT_GT(whole->margin, 0.0) << said << " / " << whole->text;
    }
    // More than one clause heard: the rival is one clause, no joiner in it.
    if (t.text.find(" and ") != std::string::npos) {
      EXPECT_EQ(whole->text.find(" and "), std::string::npos) << whole->text;
    }
  }
  EXPECT_GE(rivals, 3);
  // en+f3's "return home", heard as two clauses: the one clause said is the
  // rival, close enough to be asked about.
  const Transcript home = ps->hear(say("return home", "en+f3", 175), every);
  if (home.text != "return home") {
    const auto whole = wholeClause(home);
    ASSERT_NE(whole, home.alternatives.end()) << home.text;
    EXPECT_EQ(whole->text, "return home");
    EXPECT_LT(whole->margin, VoiceConfig{}.clause_margin);
  }
  // Where no other reading would fly otherwise, there is nothing to weigh.
  const Transcript quiet =
      ps->hear(say("come down"), [](const std::string&, const std::string&) { return false; });
  EXPECT_EQ(wholeClause(quiet), quiet.alternatives.end());
}

// A confirmation can be answered aloud: "yes" and "no" are in the grammar.
TEST(SpokenCommands, YesAndNoAreHeard) {
  auto ps = makePocketsphinx(VoiceConfig{}, corridorWorld());
  for (const char* word : {"yes", "no"}) {
    Audio a = decodeWav(synthesizeSpeech(word));
    trimAndNormalize(a);
    EXPECT_EQ(ps->transcribe(a), word);
  }
}

ServerConfig withPocketsphinx() {
  ServerConfig c = testConfig();
  c.voice.transcriber = "pocketsphinx";
  return c;
}

TEST(SpokenCommands, TheVoiceRouteFliesWhatWasSaid) {
  TestServer s(withPocketsphinx(), makeBuiltinProvider());
  EventStream events(s.port());
  ASSERT_TRUE(events.waitConnected());
  auto c = s.client();
  auto r =
      c.Post("/api/v1/voice", synthesizeSpeech("take off to one point five meters"), "audio/wav");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json body = json::parse(r->body);
  EXPECT_EQ(body["transcriber"], "pocketsphinx");
  EXPECT_EQ(body["script"]["steps"][0]["altitude_m"], 1.5) << body.dump();
  // The transcript is streamed as the user's words, before the reply.
  const auto said = events.waitEvent("user_message", 25.0);
  ASSERT_TRUE(said);
  EXPECT_EQ((*said)["source"], "voice");
  EXPECT_EQ((*said)["text"], body["transcript"]);
  ASSERT_TRUE(s.waitSim([&] { return s.agent().truth().position_m.z() > 1.3; }, 75.0));
}

TEST(SpokenCommands, BadAudioOverHttpGetsA4xxAndNothingMoves) {
  ServerConfig config = withPocketsphinx();
  config.voice.max_audio_bytes = 200000;
  config.voice.max_audio_s = 3.0;
  TestServer s(config, makeBuiltinProvider());
  auto c = s.client();
  auto code = [&](const std::string& body, const char* type = "audio/wav") {
    auto r = c.Post("/api/v1/voice", body, type);
    return r ? std::make_pair(r->status, json::parse(r->body)["error"]["code"].get<std::string>())
             : std::make_pair(0, std::string());
  };
  EXPECT_EQ(code(""), std::make_pair(400, std::string("invalid_audio")));
  EXPECT_EQ(code("ID3 this is an mp3"), std::make_pair(400, std::string("invalid_audio")));
  EXPECT_EQ(code(encodeWav(sine(300, 16000, 4.0), 16000)),
            std::make_pair(400, std::string("invalid_audio")));
  EXPECT_EQ(code(std::string(300000, 'x')).first, 413);
  httplib::MultipartFormDataItems no_file = {{"note", "hello", "", ""}};
  auto r = c.Post("/api/v1/voice", no_file);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_TRUE(s.agent().truth().landed);
  EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);
}

/// An OpenAI-compatible /v1/audio/transcriptions (and whisper.cpp's /inference)
/// that checks the multipart request it gets.
class MockWhisper {
 public:
  MockWhisper() {
    auto handler = [this](const httplib::Request& req, httplib::Response& res) {
      std::lock_guard lock(m_);
      ++calls;
      path = req.path;
      if (delay_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
      if (status != 200) {
        res.status = status;
        return;
      }
      problems.clear();
      if (!req.is_multipart_form_data()) problems.push_back("not multipart");
      if (!req.has_file("file")) problems.push_back("no file part");
      const auto f = req.get_file_value("file");
      if (f.filename.empty()) problems.push_back("the file part has no filename");
      if (f.content_type != "audio/wav") problems.push_back("file type " + f.content_type);
      if (f.content.rfind("RIFF", 0) != 0)
        problems.push_back("the file is not a WAV");
      else
        heard_seconds = decodeWav(f.content).seconds();
      fields.clear();
      for (const auto& [k, v] : req.files)
        if (k != "file") fields[k] = v.content;
      auth = req.get_header_value("Authorization");
      res.set_content(answer.dump(), "application/json");
    };
    server_.Post("/v1/audio/transcriptions", handler);
    server_.Post("/inference", handler);
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    waitFor([&] { return server_.is_running(); }, 5);
  }
  ~MockWhisper() {
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  std::mutex m_;
  int calls = 0, status = 200;
  double delay_s = 0, heard_seconds = 0;
  std::string path, auth;
  json answer = {{"text", " Take off and fly to the end of the corridor."}};
  std::vector<std::string> problems;
  std::map<std::string, std::string> fields;

 private:
  httplib::Server server_;
  int port_ = -1;
  std::thread thread_;
};

TEST(Whisper, SendsAMultipartRequestAndFliesTheTranscript) {
  MockWhisper mock;
  ServerConfig config = testConfig();
  config.voice.transcriber = "whisper";
  config.voice.whisper_url = mock.url() + "/v1";
  config.voice.whisper_model = "whisper-1";
  config.voice.whisper_key = "sk-whisper-test-key";
  TestServer s(config, makeBuiltinProvider());
  const std::string audio = encodeWav(sine(300, 44100, 1.5), 44100);
  auto c = s.client();
  // Multipart from the client, as a phone app would send it.
  httplib::MultipartFormDataItems form = {{"file", audio, "speech.wav", "audio/wav"}};
  auto r = c.Post("/api/v1/voice", form);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json body = json::parse(r->body);
  EXPECT_EQ(body["transcriber"], "whisper");
  EXPECT_EQ(body["transcript"], "Take off and fly to the end of the corridor.");
  EXPECT_EQ(body["script"]["steps"][1]["landmark"], "end_of_corridor");
  std::lock_guard lock(mock.m_);
  EXPECT_EQ(mock.path, "/v1/audio/transcriptions");
  EXPECT_TRUE(mock.problems.empty()) << mock.problems[0];
  EXPECT_EQ(mock.fields["model"], "whisper-1");
  EXPECT_EQ(mock.fields["response_format"], "verbose_json");
  EXPECT_NEAR(mock.heard_seconds, 1.5, 0.01);  // resampled to 16 kHz, same length
  EXPECT_EQ(mock.auth, "Bearer sk-whisper-test-key");
}

TEST(Whisper, WhisperCppUsesInference) {
  MockWhisper mock;
  ServerConfig config = testConfig();
  config.voice.transcriber = "whisper";
  config.voice.whisper_api = "whisper.cpp";
  config.voice.whisper_url = mock.url();
  TestServer s(config, makeBuiltinProvider());
  auto c = s.client();
  auto r = c.Post("/api/v1/voice", encodeWav(sine(300, 16000, 1.0), 16000), "audio/wav");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  std::lock_guard lock(mock.m_);
  EXPECT_EQ(mock.path, "/inference");
  EXPECT_EQ(mock.fields.count("model"), 0u);
  EXPECT_TRUE(mock.problems.empty());
}

TEST(Whisper, DownSlowOrFailingServiceIsA503AndNoMotion) {
  const std::string audio = encodeWav(sine(300, 16000, 1.0), 16000);
  {
    ServerConfig config = testConfig();
    config.voice.transcriber = "whisper";
    config.voice.whisper_url = "http://127.0.0.1:1/v1";
    TestServer s(config, makeBuiltinProvider());
    auto r = s.client().Post("/api/v1/voice", audio, "audio/wav");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 503);
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "transcriber_unavailable");
  }
  MockWhisper mock;
  ServerConfig config = testConfig();
  config.voice.transcriber = "whisper";
  config.voice.whisper_url = mock.url() + "/v1";
  config.voice.timeout_s = 0.3;  // the service answers after 3 s, ten timeouts later
  TestServer s(config, makeBuiltinProvider());
  {
    std::lock_guard lock(mock.m_);
    mock.delay_s = 3.0;
  }
  auto slow = s.client().Post("/api/v1/voice", audio, "audio/wav");
  ASSERT_TRUE(slow);
  EXPECT_EQ(slow->status, 503);
  EXPECT_NE(json::parse(slow->body)["error"]["message"].get<std::string>().find("no answer"),
            std::string::npos);
  {
    std::lock_guard lock(mock.m_);
    mock.delay_s = 0;
    mock.status = 500;
  }
  auto failing = s.client().Post("/api/v1/voice", audio, "audio/wav");
  ASSERT_TRUE(failing);
  EXPECT_EQ(failing->status, 503);
  EXPECT_NE(json::parse(failing->body)["error"]["message"].get<std::string>().find("HTTP 500"),
            std::string::npos);
  EXPECT_TRUE(s.agent().truth().landed);
}

/// A whisper answer in verbose_json: the text, one segment with its mean log
/// probability (exp(-1.5) = 0.22, exp(-0.05) = 0.95) and no-speech probability.
json verbose(const std::string& text, double avg_logprob) {
  return {{"text", text},
          {"segments", {{{"text", text}, {"avg_logprob", avg_logprob}, {"no_speech_prob", 0.01}}}}};
}

struct UnsureVoice {
  MockWhisper mock;
  ServerConfig config = testConfig();
  UnsureVoice(const std::string& text, double avg_logprob, double timeout_s = 20.0) {
    config.voice.transcriber = "whisper";
    config.voice.whisper_url = mock.url() + "/v1";
    config.voice.confirm_timeout_s = timeout_s;
    std::lock_guard lock(mock.m_);
    mock.answer = verbose(text, avg_logprob);
  }
};

json say(TestServer& s) {
  auto c = s.client();
  auto r = c.Post("/api/v1/voice", encodeWav(sine(300, 16000, 1.0), 16000), "audio/wav");
  EXPECT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  return json::parse(r->body);
}

// Over the voice route: a heard motion whose close alternative (another
// direction, here) fits the audio within voice.alternative_margin is asked
// about with that alternative, and nothing moves; with a margin no
// alternative meets, the same words fly at once.
TEST(SpokenCommands, AMotionWithACloseAlternativeIsAskedAbout) {
  const std::string wav = synthesizeSpeech("take off to two meters");
  for (const double margin : {1000.0, -1000.0}) {
    ServerConfig config = withPocketsphinx();
    config.voice.alternative_margin = margin;
    TestServer s(config, makeBuiltinProvider());
    auto r = s.client().Post("/api/v1/voice", wav, "audio/wav");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const json body = json::parse(r->body);
    EXPECT_EQ(body["transcript"], "take off to two meters");
    if (margin > 0) {
      ASSERT_TRUE(body.contains("confirmation")) << body.dump();
      // The word in doubt is one of those heard; the alternative, when it is
      // a sentence of the grammar, is named in the question, else the word.
      const std::string doubt = body["confirmation"].value("in_doubt", "");
      EXPECT_NE(std::string(" take off to two meters ").find(" " + doubt + " "), std::string::npos)
          << body.dump();
      const std::string alt = body["confirmation"].value("alternative", doubt);
      EXPECT_FALSE(alt.empty()) << body.dump();
      EXPECT_NE(alt, "take off to two meters");
      EXPECT_NE(body["reply"].get<std::string>().find(alt), std::string::npos);
      EXPECT_FALSE(body.contains("mission"));
      EXPECT_TRUE(s.agent().truth().landed);
    } else {
      EXPECT_FALSE(body.contains("confirmation")) << body.dump();
      EXPECT_TRUE(body.contains("mission")) << body.dump();
    }
  }
}

// A motion heard unsurely is asked about; nothing moves until a yes.
TEST(Confirmation, AnUnsureMotionIsAskedAboutAndAYesFliesIt) {
  UnsureVoice v("take off and fly to the end of the corridor", -1.5);
  TestServer s(v.config, makeBuiltinProvider());
  EventStream events(s.port());
  ASSERT_TRUE(events.waitConnected());
  const json asked = say(s);
  EXPECT_NEAR(asked["confidence"].get<double>(), std::exp(-1.5) * 0.99, 1e-6);
  ASSERT_TRUE(asked.contains("confirmation")) << asked.dump();
  EXPECT_FALSE(asked.contains("mission"));
  EXPECT_EQ(asked["confirmation"]["heard"], "take off and fly to the end of the corridor");
  EXPECT_NE(asked["reply"].get<std::string>().find("Shall I?"), std::string::npos);
  EXPECT_EQ(asked["script"]["steps"][1]["landmark"], "end_of_corridor");  // what a yes would fly
  ASSERT_TRUE(events.waitEvent("confirmation_requested", 10.0));
  EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);
  EXPECT_TRUE(s.agent().truth().landed);
  // "yes" (typed here; spoken works the same) flies what was heard.
  const auto [st, yes] = s.post("/api/v1/chat", {{"text", "yes"}});
  ASSERT_EQ(st, 200) << yes.dump();
  EXPECT_EQ(yes["confirmation"]["answer"], "yes");
  ASSERT_TRUE(yes.contains("mission")) << yes.dump();
  EXPECT_EQ(yes["script"], asked["script"]);
  ASSERT_TRUE(s.waitSim([&] { return s.agent().truth().position_m.z() > 0.8; }, 30.0));
  // Answered once: a second yes has nothing to confirm.
  const auto [st2, again] = s.post("/api/v1/chat", {{"text", "yes"}});
  EXPECT_EQ(st2, 200);
  EXPECT_FALSE(again.contains("mission"));
  EXPECT_NE(again["reply"].get<std::string>().find("nothing waiting"), std::string::npos);
}

TEST(Confirmation, ANoDropsItAndALateYesIsRefused) {
  {
    UnsureVoice v("take off", -1.5);
    TestServer s(v.config, makeBuiltinProvider());
    ASSERT_TRUE(say(s).contains("confirmation"));
    const auto [st, no] = s.post("/api/v1/chat", {{"text", "no thanks"}});
    EXPECT_EQ(no["confirmation"]["answer"], "no");
    const auto [st2, yes] = s.post("/api/v1/chat", {{"text", "yes"}});
    EXPECT_FALSE(yes.contains("mission"));
    EXPECT_EQ(s.get("/api/v1/missions").second["missions"].size(), 0u);
    EXPECT_TRUE(s.agent().truth().landed);
  }
  {
    UnsureVoice v("take off", -1.5, /*timeout_s=*/0.05);
    TestServer s(v.config, makeBuiltinProvider());
    ASSERT_TRUE(say(s).contains("confirmation"));
    // Past its expiry for sure (this waits longer than the timeout, whatever the load).
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const auto [st, yes] = s.post("/api/v1/chat", {{"text", "yes"}});
    EXPECT_EQ(yes["confirmation"]["answer"], "expired");
    EXPECT_FALSE(yes.contains("mission"));
    EXPECT_TRUE(s.agent().truth().landed);
  }
}

// A stop needs no confirmation, however unsure: it only makes things safer.
TEST(Confirmation, AStopIsNeverAskedAbout) {
  UnsureVoice v("stop", -3.0);
  TestServer s(v.config, makeBuiltinProvider());
  const json r = say(s);
  EXPECT_TRUE(r["stopped"].get<bool>()) << r.dump();
  EXPECT_FALSE(r.contains("confirmation"));
}

// Heard surely, it flies at once; a question heard unsurely is just answered.
TEST(Confirmation, ASureMotionFliesAndAQuestionIsAnswered) {
  {
    UnsureVoice v("take off", -0.05);
    TestServer s(v.config, makeBuiltinProvider());
    const json r = say(s);
    EXPECT_FALSE(r.contains("confirmation"));
    EXPECT_TRUE(r.contains("mission")) << r.dump();
  }
  {
    UnsureVoice v("where are you", -2.0);
    TestServer s(v.config, makeBuiltinProvider());
    const json r = say(s);
    EXPECT_FALSE(r.contains("confirmation"));
    EXPECT_NE(r["reply"].get<std::string>().find("on the ground"), std::string::npos);
  }
}

// Heard, a clause that does not fit the vehicle's state as the request
// unfolds (a take-off while flying, a landing on the ground) is likelier a
// mishearing than what was said: the varied set's en-gb heard "take off to
// two meters and land" as "... and launch", which took off and stayed up.
// Asked about however sure the transcriber is; typed, it is a note only.
TEST(Confirmation, AClauseThatDoesNotFitTheVehiclesStateIsAskedAbout) {
  const auto world = corridorWorld();
  skills::VehicleSnapshot landed;
  const VoiceConfig config;
  const auto launch = skills::interpret("take off to two meters and launch", world, landed);
  ASSERT_TRUE(launch.script);
  EXPECT_EQ(launch.script->at("steps").size(), 1u);
  ASSERT_EQ(launch.left_out.size(), 1u);
  const Transcript heard{"take off to two meters and launch", 0.99, {}};
  EXPECT_NE(doubtOf(heard, *launch.script, config, launch.left_out).find("does not fit"),
            std::string::npos);
  const auto land = skills::interpret("take off to two meters and land", world, landed);
  ASSERT_TRUE(land.script);
  EXPECT_TRUE(land.left_out.empty());
  EXPECT_EQ(doubtOf(heard, *land.script, config, land.left_out), "");
  EXPECT_FALSE(skills::interpret("land", world, landed).left_out.empty());
  // Over the voice route, from a transcriber sure of what it heard.
  UnsureVoice v("take off and take off", -0.05);
  TestServer s(v.config, makeBuiltinProvider());
  const json r = say(s);
  ASSERT_TRUE(r.contains("confirmation")) << r.dump();
  EXPECT_NE(r["confirmation"]["reason"].get<std::string>().find("a take-off while flying"),
            std::string::npos)
      << r.dump();
  EXPECT_FALSE(r.contains("mission"));
  EXPECT_TRUE(s.agent().truth().landed);
}

// A close alternative that would fly otherwise, fitting the audio nearly as
// well as what was heard, is asked about; a distant one, or one that means
// the same, is not.
TEST(Confirmation, ACloseAlternativeThatFliesOtherwiseIsAskedAbout) {
  const auto world = corridorWorld();
  skills::VehicleSnapshot flying;
  flying.flying = true;
  flying.position_m = Eigen::Vector3d(5, 0, 1.2);
  const auto matters = meaningChanges(world, flying);
  EXPECT_TRUE(matters("turn left twenty degrees", "turn left ninety degrees"));
  EXPECT_TRUE(matters("move back one meter", "move up one meter"));
  EXPECT_TRUE(matters("fly to the end of the corridor slow", "fly to the end of the corridor"));
  EXPECT_FALSE(matters("go forward three meters", "go forward three metres"));  // the same
  EXPECT_FALSE(matters("how many people did you see", "what did you see"));     // no script
  EXPECT_FALSE(matters("fly to the start", "fly to the stop"));  // a stop is said on purpose
  VoiceConfig config;
  Transcript heard{
      "turn left twenty degrees", -1.0, {{"turn left ninety degrees", 3.0, "twenty", true}}};
  const auto script = skills::interpret(heard.text, world, flying).script;
  ASSERT_TRUE(script);
  const std::string why = doubtOf(heard, *script, config);
  EXPECT_NE(why.find("turn left ninety degrees"), std::string::npos) << why;
  // No sentence of the grammar is no question to put to a user: the word in doubt is.
  heard.alternatives.push_back({"turn left twenty five degrees", 2.0, "degrees", false});
  EXPECT_NE(doubtOf(heard, *script, config).find("not sure I heard \"degrees\" right"),
            std::string::npos)
      << doubtOf(heard, *script, config);
  heard.alternatives.pop_back();
  heard.alternatives[0].margin = config.alternative_margin + 1.0;
  EXPECT_EQ(doubtOf(heard, *script, config), "");
  // A whole clause of another kind (nothing in doubt but the whole) is held to
  // voice.clause_margin: asked within it, not between it and the word margin.
  ASSERT_LT(config.clause_margin, config.alternative_margin);
  heard.alternatives.push_back({"return home", config.clause_margin - 0.5, "", true});
  EXPECT_NE(doubtOf(heard, *script, config).find("may have been \"return home\""),
            std::string::npos)
      << doubtOf(heard, *script, config);
  heard.alternatives.back().margin = 0.5 * (config.clause_margin + config.alternative_margin);
  EXPECT_EQ(doubtOf(heard, *script, config), "");
  heard.alternatives.pop_back();
  // Heard in noise, a motion is asked about whatever its alternatives ...
  heard.snr_db = config.confirm_below_snr_db - 1.0;
  EXPECT_NE(doubtOf(heard, *script, config).find("noisy"), std::string::npos)
      << doubtOf(heard, *script, config);
  heard.snr_db = config.confirm_below_snr_db + 1.0;
  EXPECT_EQ(doubtOf(heard, *script, config), "");
  // What does not move is done however close its alternatives or loud the noise.
  Transcript count{"how many people did you see", -1.0, {{"turn left", -5.0, "how", false}}};
  count.snr_db = 0.0;
  const auto counting = skills::interpret(count.text, world, flying).script;
  ASSERT_TRUE(counting);
  EXPECT_EQ(doubtOf(count, *counting, config), "");
}

}  // namespace
}  // namespace sf::server::testing
