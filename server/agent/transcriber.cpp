#include "server/agent/transcriber.hpp"

#include "server/agent/http_client.hpp"
#include "server/agent/log.hpp"
#include "skills/lexicon.hpp"

#include <curl/curl.h>
#include <pocketsphinx.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

namespace sf::server {

namespace {

std::vector<std::string> words(const std::string& text) {
  std::vector<std::string> out;
  std::string w;
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '\'') {
      w.push_back(static_cast<char>(std::tolower(u)));
    } else if (!w.empty()) {
      out.push_back(w);
      w.clear();
    }
  }
  if (!w.empty()) out.push_back(w);
  return out;
}

/// "a | b | c" of the alternatives whose every word is known; with `weighted`,
/// the first ones (the lexicon lists the usual words first) are more likely:
/// "/4/ a | /3/ b | /1/ c".
std::string alternatives(const std::vector<std::string>& options,
                         const std::function<bool(const std::string&)>& known,
                         bool weighted = false) {
  std::string out;
  int rank = 0;
  for (const auto& o : options) {
    // Keep the JSGF syntax of the option; check only its plain words.
    std::string plain;
    for (char c : o)
      if (c != '[' && c != ']' && c != '(' && c != ')' && c != '|') plain.push_back(c);
    bool ok = true;
    std::istringstream in(plain);
    for (std::string w; in >> w;)
      if (w[0] != '<' && !known(w)) ok = false;
    if (!ok) continue;
    if (!out.empty()) out += " | ";
    if (weighted) {
      out += '/';
      out += std::to_string(std::max(1, 4 - rank++));
      out += "/ ";
    }
    out += o;
  }
  return out.empty() ? "<NULL>" : out;
}

// ------------------------------------------------------------------ pocketsphinx

class Pocketsphinx final : public Transcriber {
 public:
  Pocketsphinx(const VoiceConfig& c, const skills::WorldInfo& world) {
    std::ifstream dict(c.dictionary);
    if (!dict)
      throw TranscriberError("the pocketsphinx dictionary " + c.dictionary +
                             " is missing (Debian package pocketsphinx-en-us)");
    for (std::string line; std::getline(dict, line);) {
      const std::size_t sp = line.find(' ');
      std::string w = line.substr(0, sp);
      if (const std::size_t paren = w.find('('); paren != std::string::npos) w.resize(paren);
      known_.insert(w);
    }
    std::ifstream mdef(c.model_dir + "/mdef");
    if (!mdef)
      throw TranscriberError("the pocketsphinx model " + c.model_dir +
                             " is missing (Debian package pocketsphinx-en-us)");
    grammar_ = commandGrammar(world, [&](const std::string& w) { return known_.count(w) > 0; });
    // The decoder's options: the model, the dictionary, then voice.pocketsphinx_options
    // (docs/voice.md says why the defaults are what they are).
    std::vector<std::string> args = {"-hmm",       c.model_dir, "-dict",
                                     c.dictionary, "-logfn",    "/dev/null"};
    std::istringstream extra(c.pocketsphinx_options);
    for (std::string a; extra >> a;) args.push_back(a);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    cmd_ln_t* config =
        cmd_ln_parse_r(nullptr, ps_args(), static_cast<int32>(argv.size()), argv.data(), FALSE);
    if (!config) throw TranscriberError("pocketsphinx refused its configuration");
    ps_ = ps_init(config);
    cmd_ln_free_r(config);
    if (!ps_) throw TranscriberError("pocketsphinx could not load " + c.model_dir);
    if (ps_set_jsgf_string(ps_, "commands", grammar_.c_str()) < 0 ||
        ps_set_search(ps_, "commands") < 0)
      throw TranscriberError("pocketsphinx refused the command grammar");
  }
  ~Pocketsphinx() override {
    if (ps_) ps_free(ps_);
  }
  std::string name() const override { return "pocketsphinx"; }
  Transcript hear(const Audio& audio) override {
    std::lock_guard lock(m_);  // one decoder, one utterance at a time
    if (ps_start_utt(ps_) < 0) throw TranscriberError("pocketsphinx could not start decoding");
    ps_process_raw(ps_, audio.samples.data(), audio.samples.size(), FALSE, TRUE);
    ps_end_utt(ps_);
    Transcript t;
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps_, &score);
    if (!hyp) return t;
    t.text = hyp;
    // No confidence: decoding with a grammar, this pocketsphinx's lattice
    // posterior (ps_get_prob) was 0 (a posterior of 1) for every utterance
    // measured, right or wrong; its n-best list took 5.8-6.2 s per second of
    // audio and scored partial sentences as high as the best (docs/voice.md).
    return t;
  }
  const std::string& grammar() const { return grammar_; }

 private:
  std::set<std::string> known_;
  std::string grammar_;
  ps_decoder_t* ps_ = nullptr;
  std::mutex m_;
};

// ------------------------------------------------------------------ whisper

/// A verbose_json answer's confidence: the geometric mean of the segments'
/// token probabilities (exp of their mean avg_logprob, weighted by length),
/// times the chance that it was speech (1 - the largest no_speech_prob);
/// -1 when the answer has no segments with those fields.
double whisperConfidence(const nlohmann::json& j) {
  if (!j.contains("segments") || !j["segments"].is_array()) return -1.0;
  double sum = 0.0, weight = 0.0, no_speech = 0.0;
  for (const auto& s : j["segments"]) {
    if (!s.is_object() || !s.contains("avg_logprob") || !s["avg_logprob"].is_number()) continue;
    const double len = s.contains("text") && s["text"].is_string()
                           ? std::max<double>(1.0, s["text"].get<std::string>().size())
                           : 1.0;
    sum += len * s["avg_logprob"].get<double>();
    weight += len;
    if (s.contains("no_speech_prob") && s["no_speech_prob"].is_number())
      no_speech = std::max(no_speech, s["no_speech_prob"].get<double>());
  }
  if (weight <= 0.0) return -1.0;
  return std::clamp(std::exp(sum / weight) * (1.0 - no_speech), 0.0, 1.0);
}

extern "C" std::size_t collect(char* data, std::size_t size, std::size_t n, void* user) {
  auto* out = static_cast<std::string*>(user);
  if (out->size() + size * n > (4u << 20)) return 0;
  out->append(data, size * n);
  return size * n;
}

class Whisper final : public Transcriber {
 public:
  explicit Whisper(const VoiceConfig& c) : c_(c) {
    url_ = c.whisper_url;
    while (!url_.empty() && url_.back() == '/') url_.pop_back();
    url_ += c.whisper_api == "whisper.cpp" ? "/inference" : "/audio/transcriptions";
    curlGlobalInit();
  }
  std::string name() const override { return "whisper"; }
  Transcript hear(const Audio& audio) override {
    const std::string wav = encodeWav(audio.samples, audio.rate_hz);
    std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> curl(curl_easy_init(), curl_easy_cleanup);
    if (!curl) throw TranscriberError("cannot create an HTTP client");
    CURL* h = curl.get();
    curl_mime* mime = curl_mime_init(h);
    std::unique_ptr<curl_mime, decltype(&curl_mime_free)> mime_guard(mime, curl_mime_free);
    curl_mimepart* part = curl_mime_addpart(mime);
    curl_mime_name(part, "file");
    curl_mime_filename(part, "speech.wav");
    curl_mime_type(part, "audio/wav");
    curl_mime_data(part, wav.data(), wav.size());
    auto field = [&](const char* name, const std::string& value) {
      curl_mimepart* p = curl_mime_addpart(mime);
      curl_mime_name(p, name);
      curl_mime_data(p, value.c_str(), CURL_ZERO_TERMINATED);
    };
    if (c_.whisper_api != "whisper.cpp") field("model", c_.whisper_model);
    // verbose_json: the text, and per segment its mean log probability and
    // the probability that it was no speech at all, when the service gives them.
    field("response_format", "verbose_json");
    field("language", "en");
    curl_slist* headers = nullptr;
    if (!c_.whisper_key.empty())
      headers = curl_slist_append(headers, ("Authorization: Bearer " + c_.whisper_key).c_str());
    std::unique_ptr<curl_slist, decltype(&curl_slist_free_all)> header_guard(headers,
                                                                             curl_slist_free_all);
    std::string body;
    char errbuf[CURL_ERROR_SIZE] = {0};
    curl_easy_setopt(h, CURLOPT_URL, url_.c_str());
    curl_easy_setopt(h, CURLOPT_MIMEPOST, mime);
    if (headers) curl_easy_setopt(h, CURLOPT_HTTPHEADER, headers);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, collect);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &body);
    curl_easy_setopt(h, CURLOPT_ERRORBUFFER, errbuf);
    curl_easy_setopt(h, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(h, CURLOPT_TIMEOUT_MS, static_cast<long>(c_.timeout_s * 1000));
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT_MS, 5000L);
    const CURLcode rc = curl_easy_perform(h);
    if (rc != CURLE_OK)
      throw TranscriberError(
          "the transcription service (" + c_.whisper_url + ") is unavailable: " +
          (rc == CURLE_OPERATION_TIMEDOUT
               ? "no answer within " + std::to_string(static_cast<int>(c_.timeout_s)) + " s"
               : std::string(errbuf[0] ? errbuf : curl_easy_strerror(rc))));
    long status = 0;
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &status);
    if (status != 200)
      throw TranscriberError("the transcription service (" + c_.whisper_url + ") answered HTTP " +
                             std::to_string(status));
    const auto j = nlohmann::json::parse(body, nullptr, false);
    if (!j.is_object() || !j.contains("text") || !j["text"].is_string())
      throw TranscriberError("the transcription service's answer has no \"text\"");
    Transcript t;
    t.text = j["text"].get<std::string>();
    t.confidence = whisperConfidence(j);
    return t;
  }

 private:
  VoiceConfig c_;
  std::string url_;
};

}  // namespace

std::string commandGrammar(const skills::WorldInfo& world,
                           const std::function<bool(const std::string&)>& known) {
  // The words are the interpreter's (skills/lexicon.json): what can be typed
  // can be said. The grammar's shape is the interpreter's rules, spoken.
  const skills::Lexicon& lx = skills::lexicon();
  auto alt = [&](const std::vector<std::string>& o) { return alternatives(o, known, true); };
  const auto left_out = lx.phrases("voice", "leave_out");
  // The first phrases of each list (the usual ones): every phrase more makes
  // the search wider and slower.
  constexpr std::size_t kMaxSpoken = 8;
  auto words = [&](const std::string& table, const std::string& name) {
    std::vector<std::string> out;
    for (const auto& p : lx.phrases(table, name))
      if (p.find_first_of("-'/") == std::string::npos &&
          std::find(left_out.begin(), left_out.end(), p) == left_out.end() &&
          out.size() < kMaxSpoken)
        out.push_back(p);
    return out;
  };
  auto all = [&](const std::string& table, std::initializer_list<const char*> names) {
    std::vector<std::string> out;
    for (const char* n : names)
      for (const auto& p : words(table, n)) out.push_back(p);
    return out;
  };
  std::vector<std::string> places;
  for (const auto& l : world.landmarks) {
    std::string name = l.name;
    std::replace(name.begin(), name.end(), '_', ' ');
    // "end of corridor" is also said "end of the corridor".
    std::string with_the = name;
    if (const std::size_t of = with_the.find(" of "); of != std::string::npos)
      with_the.insert(of + 4, "[the] ");
    places.push_back(with_the);
  }
  std::ostringstream g;
  g << "#JSGF V1.0;\ngrammar safeflight;\n"
    << "public <request> = <answer> | <clause> ( [<joiner>] <clause> )*;\n"
    << "<joiner> = " << alt(words("connectives", "sequence")) << ";\n"
    << "<clause> = <takeoff> | <land> | <goto> | <move> | <turn> | <hover> | <scan> | <count> | "
       "<home> | <stop> | <shape> | <check> | <see> | <question>;\n"
    << "<answer> = " << alt(all("answers", {"yes", "no"})) << ";\n"
    << "<takeoff> = (" << alt(words("concepts", "takeoff")) << ") [to <number> <meters>];\n"
    << "<land> = (" << alt(all("concepts", {"land", "descend"})) << ") [now] [here];\n"
    << "<goto> = (" << alt(words("concepts", "go")) << ") to [the] <place> [<speed>];\n"
    << "<place> = " << alt(places.empty() ? std::vector<std::string>{"start"} : places) << ";\n"
    << "<speed> = " << alt(all("speeds", {"slow", "fast"})) << ";\n"
    << "<move> = (" << alt(words("concepts", "go")) << ") <direction> <number> <meters> | ("
    << alt(words("concepts", "go")) << ") <number> <meters> <direction> | ("
    << alt(all("concepts", {"ascend", "descend"})) << ") <number> <meters>;\n"
    << "<direction> = "
    << alt(all("directions", {"forward", "back", "left", "right", "up", "down"})) << ";\n"
    << "<turn> = (" << alt(words("concepts", "turn")) << ") (left | right | around) [<number> "
    << "degrees] | (" << alt(words("concepts", "turn")) << ") <number> degrees ["
    << alt({"clockwise", "counterclockwise", "anticlockwise", "left", "right"}) << "];\n"
    << "<hover> = (" << alt(words("concepts", "hover")) << ") [for <number> (seconds | minutes)];\n"
    << "<scan> = " << alt(words("concepts", "scan")) << ";\n"
    << "<count> = (" << alt(words("questions", "how_many")) << ") [the] people [("
    << alt({"can you see", "are there", "do you see", "did you see", "you saw"}) << ")];\n"
    << "<see> = " << alt(words("questions", "what_see")) << ";\n"
    << "<question> = " << alt(all("questions", {"where", "battery", "status"})) << ";\n"
    << "<home> = " << alt(all("concepts", {"home", "back_verb"})) << ";\n"
    << "<stop> = " << alt(words("concepts", "stop")) << ";\n"
    << "<shape> = fly a <number> (meter | metre) (square | triangle) | fly a <number> by <number> "
       "(meter | metre) rectangle [to the (left | right)] | fly a circle with a radius of <number> "
       "<meters>;\n"
    << "<check> = (" << alt(words("questions", "check_at")) << ") (at | near | behind) [the] "
    << "<place>;\n"
    << "<meters> = " << alt({"meter", "meters", "metre", "metres"}) << ";\n"
    << "<digit> = one | two | three | four | five | six | seven | eight | nine;\n"
    << "<teen> = ten | eleven | twelve | thirteen | fourteen | fifteen | sixteen | seventeen | "
       "eighteen | nineteen;\n"
    << "<tens> = twenty | thirty | forty | fifty | sixty | seventy | eighty | ninety;\n"
    << "<number> = <digit> | <teen> | <tens> [<digit>] | <digit> point <digit> | <digit> and a "
       "half | half a | a | zero point <digit> | one hundred [and] (twenty | eighty) | three "
       "hundred [and] sixty;\n";
  return g.str();
}

WordErrors wordErrors(const std::string& reference, const std::string& hypothesis) {
  const auto r = words(reference), h = words(hypothesis);
  // Levenshtein over words, remembering the kind of each edit.
  struct Cell {
    int cost = 0, s = 0, d = 0, i = 0;
  };
  std::vector<std::vector<Cell>> t(r.size() + 1, std::vector<Cell>(h.size() + 1));
  for (std::size_t a = 1; a <= r.size(); ++a)
    t[a][0] = {static_cast<int>(a), 0, static_cast<int>(a), 0};
  for (std::size_t b = 1; b <= h.size(); ++b)
    t[0][b] = {static_cast<int>(b), 0, 0, static_cast<int>(b)};
  for (std::size_t a = 1; a <= r.size(); ++a)
    for (std::size_t b = 1; b <= h.size(); ++b) {
      Cell best = t[a - 1][b - 1];
      if (r[a - 1] != h[b - 1]) {
        ++best.cost;
        ++best.s;
      }
      Cell del = t[a - 1][b];
      ++del.cost;
      ++del.d;
      Cell ins = t[a][b - 1];
      ++ins.cost;
      ++ins.i;
      if (del.cost < best.cost) best = del;
      if (ins.cost < best.cost) best = ins;
      t[a][b] = best;
    }
  const Cell& c = t[r.size()][h.size()];
  return {c.s, c.d, c.i, static_cast<int>(r.size())};
}

std::unique_ptr<Transcriber> makePocketsphinx(const VoiceConfig& config,
                                              const skills::WorldInfo& world) {
  return std::make_unique<Pocketsphinx>(config, world);
}
std::unique_ptr<Transcriber> makeWhisper(const VoiceConfig& config) {
  if (config.whisper_url.empty())
    throw TranscriberError("the whisper transcriber needs voice.whisper_url");
  return std::make_unique<Whisper>(config);
}
std::unique_ptr<Transcriber> makeTranscriber(const VoiceConfig& config,
                                             const skills::WorldInfo& world) {
  if (config.transcriber == "none") return nullptr;
  if (config.transcriber == "whisper") return makeWhisper(config);
  return makePocketsphinx(config, world);
}

}  // namespace sf::server
