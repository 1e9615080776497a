#include "server/agent/transcriber.hpp"

#include "server/agent/http_client.hpp"
#include "server/agent/log.hpp"
#include "skills/lexicon.hpp"

#include <curl/curl.h>
#include <pocketsphinx.h>
#include <sphinxbase/fsg_model.h>
#include <sphinxbase/jsgf.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <span>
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

/// Whether `words` take the decoder's own reading of a grammar (its finite
/// state graph) from its start to its end: a sentence it could have heard.
bool fsgAccepts(fsg_model_t* fsg, const std::vector<std::string>& words) {
  const int n = fsg_model_n_state(fsg);
  std::vector<char> at(static_cast<std::size_t>(n), 0);
  // The states reached from `at` without a word (the graph's null arcs).
  auto close = [&] {
    std::vector<int> todo;
    for (int s = 0; s < n; ++s)
      if (at[static_cast<std::size_t>(s)]) todo.push_back(s);
    while (!todo.empty()) {
      const int s = todo.back();
      todo.pop_back();
      for (fsg_arciter_t* it = fsg_model_arcs(fsg, s); it; it = fsg_arciter_next(it)) {
        const fsg_link_t* l = fsg_arciter_get(it);
        if (fsg_link_wid(l) < 0 && !at[static_cast<std::size_t>(fsg_link_to_state(l))]) {
          at[static_cast<std::size_t>(fsg_link_to_state(l))] = 1;
          todo.push_back(fsg_link_to_state(l));
        }
      }
    }
  };
  at[static_cast<std::size_t>(fsg_model_start_state(fsg))] = 1;
  close();
  for (const auto& w : words) {
    const int id = fsg_model_word_id(fsg, w.c_str());
    if (id < 0) return false;
    std::vector<char> next(static_cast<std::size_t>(n), 0);
    bool any = false;
    for (int s = 0; s < n; ++s) {
      if (!at[static_cast<std::size_t>(s)]) continue;
      for (fsg_arciter_t* it = fsg_model_arcs(fsg, s); it; it = fsg_arciter_next(it)) {
        const fsg_link_t* l = fsg_arciter_get(it);
        if (fsg_link_wid(l) != id) continue;
        next[static_cast<std::size_t>(fsg_link_to_state(l))] = 1;
        any = true;
      }
    }
    if (!any) return false;
    at = std::move(next);
    close();
  }
  return at[static_cast<std::size_t>(fsg_model_final_state(fsg))] != 0;
}

/// Phone edits (substitutions, insertions, deletions) from one pronunciation to another.
int phoneEdits(const std::vector<std::string>& a, const std::vector<std::string>& b) {
  std::vector<int> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    int diag = row[0];
    row[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// The plain words of a JSGF grammar (its rule names, weights and syntax left out).
std::set<std::string> grammarWords(const std::string& grammar) {
  std::set<std::string> out;
  std::string body = grammar.substr(std::min(grammar.size(), grammar.find("public")));
  bool in_rule = false, in_weight = false;
  std::string w;
  auto flush = [&] {
    if (!w.empty() && w != "public" && w != "NULL") out.insert(w);
    w.clear();
  };
  for (char c : body) {
    if (c == '<') in_rule = true;
    if (c == '/') in_weight = !in_weight;
    const auto u = static_cast<unsigned char>(c);
    if (!in_rule && !in_weight && (std::islower(u) || c == '\'' || c == '-'))
      w.push_back(c);
    else
      flush();
    if (c == '>') in_rule = false;
  }
  flush();
  return out;
}

/// The grammar's classes of words said in one another's place: the
/// single-word alternatives of each rule ("<direction> = forward | back |
/// ..."), a rule made of other rules taking theirs ("<number> = <digit> |
/// <teen> | ..."). For each word, the others of its classes.
std::map<std::string, std::set<std::string>> wordClasses(const std::string& grammar) {
  std::map<std::string, std::vector<std::string>> alternatives;  // rule -> its top-level options
  std::istringstream in(grammar);
  for (std::string line; std::getline(in, line);) {
    const std::size_t eq = line.find(" = "), open = line.find('<');
    if (eq == std::string::npos || open == std::string::npos || open > eq) continue;
    const std::string rule = line.substr(open, line.find('>', open) - open + 1);
    std::string body = line.substr(eq + 3);
    if (!body.empty() && body.back() == ';') body.pop_back();
    int depth = 0;
    std::string option;
    auto flush = [&] {
      std::string plain;  // the option without its weight
      std::istringstream words(option);
      for (std::string w; words >> w;)
        if (w.front() != '/') plain += (plain.empty() ? "" : " ") + w;
      alternatives[rule].push_back(plain);
      option.clear();
    };
    for (char ch : body) {
      depth += ch == '(' || ch == '[';
      depth -= ch == ')' || ch == ']';
      if (ch == '|' && depth == 0)
        flush();
      else
        option.push_back(ch);
    }
    flush();
  }
  auto single = [](const std::string& o) {
    return !o.empty() && o.find(' ') == std::string::npos &&
           o.find_first_of("<>()[]") == std::string::npos;
  };
  std::map<std::string, std::set<std::string>> out;
  for (const auto& [rule, options] : alternatives) {
    std::set<std::string> members;
    for (const auto& o : options) {
      if (single(o)) members.insert(o);
      const auto sub = alternatives.find(o);  // an option that is one rule
      if (o.front() == '<' && sub != alternatives.end())
        for (const auto& so : sub->second)
          if (single(so)) members.insert(so);
    }
    if (members.size() >= 2 && members.size() <= 40)
      for (const auto& m : members)
        for (const auto& other : members)
          if (other != m) out[m].insert(other);
    // Options alike but for one word ("middle of [the] corridor", "end of
    // [the] corridor"): the two words are said in each other's place.
    auto tokens = [](const std::string& o) {
      std::vector<std::string> t;
      std::istringstream split(o);
      for (std::string w; split >> w;) t.push_back(w);
      return t;
    };
    for (std::size_t i = 0; i < options.size(); ++i)
      for (std::size_t j = i + 1; j < options.size(); ++j) {
        const auto a = tokens(options[i]), b = tokens(options[j]);
        if (a.size() < 2 || a.size() != b.size()) continue;
        std::size_t differ = 0, at = 0;
        for (std::size_t k = 0; k < a.size(); ++k)
          if (a[k] != b[k]) ++differ, at = k;
        if (differ == 1 && single(a[at]) && single(b[at])) {
          out[a[at]].insert(b[at]);
          out[b[at]].insert(a[at]);
        }
      }
  }
  return out;
}

/// The kinds of clause of commandGrammar that move the vehicle (its
/// <clause> rule less the questions, the counts, the answers and the stop).
constexpr const char* kMotionClauses[] = {"<takeoff>", "<land>", "<goto>", "<move>",  "<turn>",
                                          "<hover>",   "<scan>", "<home>", "<shape>", "<check>"};

/// A grammar's rules but its public one and <clause>: what a grammar of one
/// clause of some kinds is written with.
std::string clauseRules(const std::string& grammar) {
  std::istringstream in(grammar);
  std::string out;
  for (std::string line; std::getline(in, line);)
    if (line.rfind('<', 0) == 0 && line.rfind("<clause>", 0) != 0) out += line + "\n";
  return out;
}

/// "public <rival> = <a> | <b> ...;" over `kinds`, with the grammar's rules.
std::string oneClauseOf(const std::vector<std::string>& kinds, const std::string& rules) {
  std::string body;
  for (const auto& k : kinds) body += (body.empty() ? "" : " | ") + k;
  return "public <rival> = " + body + ";\n" + rules;
}

class Pocketsphinx final : public Transcriber {
 public:
  Pocketsphinx(const VoiceConfig& c, const skills::WorldInfo& world) {
    std::ifstream dict(c.dictionary);
    if (!dict)
      throw TranscriberError("the pocketsphinx dictionary " + c.dictionary +
                             " is missing (Debian package pocketsphinx-en-us)");
    std::map<std::string, std::vector<std::vector<std::string>>> pronunciations;
    for (std::string line; std::getline(dict, line);) {
      std::istringstream in(line);
      std::string w;
      in >> w;
      if (const std::size_t paren = w.find('('); paren != std::string::npos) w.resize(paren);
      if (w.empty()) continue;
      std::vector<std::string> phones;
      for (std::string ph; in >> ph;) phones.push_back(ph);
      pronunciations[w].push_back(std::move(phones));
    }
    std::ifstream mdef(c.model_dir + "/mdef");
    if (!mdef)
      throw TranscriberError("the pocketsphinx model " + c.model_dir +
                             " is missing (Debian package pocketsphinx-en-us)");
    grammar_ =
        commandGrammar(world, [&](const std::string& w) { return pronunciations.count(w) > 0; });
    sound_alikes_ = soundAlikes(grammarWords(grammar_), pronunciations, c.sound_alike_edits);
    classes_ = wordClasses(grammar_);
    // The decoder's options: the model, the dictionary, then voice.pocketsphinx_options
    // (docs/voice.md says why the defaults are what they are); one pair of
    // decoders for each of voice.vtln_warps, the spectrum stretched by that
    // factor (vocal tracts differ in length: a warp of 1.2 brought a female
    // synthetic voice's commands from 12 to 15 of 24 intended).
    if (c.vtln_warps.empty()) throw TranscriberError("voice.vtln_warps is empty");
    // Where the grammar's decoders write each utterance's senone scores.
    std::string dir =
        (std::filesystem::temp_directory_path() / "safeflight-senones-XXXXXX").string();
    if (!mkdtemp(dir.data()))
      throw TranscriberError("could not make a directory for the senone scores in " +
                             std::filesystem::temp_directory_path().string());
    senone_dir_.path = dir;
    for (const double warp : c.vtln_warps) {
      const std::string options =
          c.pocketsphinx_options +
          (warp == 1.0 ? "" : " -warp_type inverse_linear -warp_params " + std::to_string(warp));
      Warped w;
      w.scores_dir = senone_dir_.path / ("warp" + std::to_string(warped_.size()));
      std::filesystem::create_directory(w.scores_dir);
      // Every senone scored: a decoder normalizes each frame's scores by the
      // best it computed, so two decodes compare only when both compute all.
      // The grammar's decoder writes them out (-senlogdir), and the close
      // alternatives are decoded from the frames of their windows (`replay`)
      // instead of scoring each window's audio again (`check`, when the
      // scores could not be read): 50 instead of 84 ms per second of audio
      // (docs/voice.md).
      w.ps.reset(decoder(c, options + " -compallsen yes -senlogdir " + w.scores_dir.string()));
      w.check.reset(decoder(c, options + " -compallsen yes"));
      // The decoder that reads scores never decodes audio: this pocketsphinx
      // sizes its table of frame positions for live decoding, and a decoder
      // that has taken a whole utterance of audio writes past it when it then
      // reads scores (valgrind: an invalid write in acmod_read_scores).
      w.replay.reset(decoder(c, options));
      for (const auto& [word, phones] : fullEndings(grammarWords(grammar_), pronunciations))
        for (ps_decoder_t* ps : {w.ps.get(), w.check.get(), w.replay.get()})
          if (ps_add_word(ps, word.c_str(), phones.c_str(), FALSE) < 0)
            throw TranscriberError("pocketsphinx refused the pronunciation " + word);
      if (ps_set_jsgf_string(w.ps.get(), "commands", grammar_.c_str()) < 0 ||
          ps_set_search(w.ps.get(), "commands") < 0)
        throw TranscriberError("pocketsphinx refused the command grammar");
      warped_.push_back(std::move(w));
    }
    sentences_ = ps_get_fsg(warped_.front().ps.get(), "commands");
    // Whole clauses heard in one another's place ("hover" heard as "land"):
    // for each kind that moves, a graph that tells a clause of that kind, and
    // the grammar of one clause of any other kind that moves.
    lmath_.reset(logmath_init(1.0001, 0, 0));
    const std::string rules = clauseRules(grammar_);
    const std::vector<std::string> all(std::begin(kMotionClauses), std::end(kMotionClauses));
    // The rivals' grammars are made into searches once, on the decoders
    // that decode them (a grammar this size takes a while to build).
    auto made = [&](const std::string& name, const std::string& grammar) {
      const std::string g = "#JSGF V1.0;\ngrammar rival;\n" + grammar;
      for (const auto& w : warped_)
        for (ps_decoder_t* ps : {w.check.get(), w.replay.get()})
          if (ps_set_jsgf_string(ps, name.c_str(), g.c_str()) < 0)
            throw TranscriberError("pocketsphinx refused the grammar of " + name);
      return name;
    };
    any_clause_ = made("rival-any", oneClauseOf(all, rules));
    for (const std::string& kind : all) {
      Clause clause;
      const std::string one = "#JSGF V1.0;\ngrammar one;\n" + oneClauseOf({kind}, rules);
      clause.jsgf.reset(jsgf_parse_string(one.c_str(), nullptr));
      jsgf_rule_t* rule = clause.jsgf ? jsgf_get_public_rule(clause.jsgf.get()) : nullptr;
      if (rule) clause.fsg.reset(jsgf_build_fsg(clause.jsgf.get(), rule, lmath_.get(), 1.0));
      if (!clause.fsg) throw TranscriberError("pocketsphinx could not read the grammar of " + kind);
      std::vector<std::string> others;
      std::copy_if(all.begin(), all.end(), std::back_inserter(others),
                   [&](const std::string& k) { return k != kind; });
      clause.others =
          made("rival-not-" + kind.substr(1, kind.size() - 2), oneClauseOf(others, rules));
      clauses_.push_back(std::move(clause));
    }
  }
  std::string name() const override { return "pocketsphinx"; }
  Transcript hear(const Audio& audio) override { return hear(audio, {}); }
  Transcript hear(const Audio& audio, const AlternativeFilter& matters) override {
    std::lock_guard lock(m_);  // one decoder, one utterance at a time
    // No score file outlives its utterance.
    struct Clear {
      const std::vector<Warped>& warped;
      ~Clear() {
        std::error_code ec;
        for (const auto& w : warped)
          for (const auto& f : std::filesystem::directory_iterator(w.scores_dir, ec))
            std::filesystem::remove(f.path(), ec);
      }
    } clear{warped_};
    {  // a cleaner of old temporary files may have taken it since
      std::error_code ec;
      for (const auto& w : warped_) std::filesystem::create_directories(w.scores_dir, ec);
    }
    Transcript t;
    // The warp under which the grammar's best sentence fits the audio best
    // (the usual maximum-likelihood choice of a speaker's warp).
    std::optional<Decoded> heard;
    const Warped* chosen = nullptr;
    for (auto& w : warped_) {
      auto d = decode(w.ps.get(), audio.samples);
      if (d && (!heard || d->score > heard->score)) {
        heard = std::move(d);
        chosen = &w;
      }
    }
    if (!heard) return t;
    check_ = chosen->check.get();
    replay_ = chosen->replay.get();
    readScores(chosen->scores_dir);  // what the alternatives are decoded from
    t.text = heard->text;
    // No posterior: decoding with a grammar, this pocketsphinx's lattice
    // posterior (ps_get_prob) was 0 (a posterior of 1) for every utterance
    // measured, right or wrong, and its n-best list took 5.8-6.2 s per second
    // of audio (docs/voice.md). Instead, the close alternatives: each heard
    // word that sounds like other words of the grammar, or is one of a class
    // (directions, numbers), or may not have been said at all, is decoded
    // again with those in its place, and the acoustic scores are compared.
    std::vector<std::string> said;
    for (const auto& w : heard->words) said.push_back(w.word);
    // Words [from, to) of what was heard, the one at `at` replaced by `word`
    // (left out when empty).
    auto sentence = [&](std::size_t from, std::size_t to, std::size_t at, const std::string& word) {
      std::string out;
      for (std::size_t k = from; k < to; ++k) {
        const std::string& w = k == at ? word : said[k];
        if (w.empty()) continue;
        if (!out.empty()) out += ' ';
        out += w;
      }
      return out;
    };
    for (std::size_t at = 0; at < said.size(); ++at) {
      std::vector<std::string> options;
      // A word that sounds like another, or may not have been said, is in
      // doubt even where the other would not make a sentence ("take off and
      // and" for "... and land"). Another of its class is an alternative only
      // where it makes one ("turn right fourteen five degrees" is none).
      auto counts = [&](const std::string& other, bool sentence_only) {
        const std::string text = sentence(0, said.size(), at, other);
        return (!sentence_only || fsgAccepts(sentences_, words(text))) &&
               (!matters || matters(t.text, text));
      };
      const auto sounds = sound_alikes_.find(said[at]);
      const auto mates = classes_.find(said[at]);
      if (sounds != sound_alikes_.end())
        for (const auto& other : sounds->second)
          if (counts(other, false)) options.push_back(other);
      if (mates != classes_.end())
        for (const auto& other : mates->second)
          if ((sounds == sound_alikes_.end() || !sounds->second.count(other)) &&
              counts(other, true))
            options.push_back(other);
      // The word not said at all (a word made of noise: "... slow").
      if (said.size() > 1 && matters && counts("", false)) options.push_back("<NULL>");
      if (options.empty()) continue;
      // The word with its neighbours on either side, in the audio they took:
      // the heard words aligned there alone, then the alternatives in the
      // word's place; every senone scored, so that the two compare.
      const std::size_t from = at > 0 ? at - 1 : 0, to = std::min(said.size(), at + 2);
      const int f0 = std::max(0, heard->words[from].first_frame - kPad);
      const int f1 = heard->words[to - 1].last_frame + kPad;
      const auto window = samplesOf(audio, f0, f1);
      if (window.empty()) continue;
      const Frames frames_of{f0, f1};
      const auto alone =
          decodeWith(window, frames_of, "public <s> = " + sentence(from, to, to, "") + ";");
      if (!alone) continue;
      std::string choice;
      for (const auto& o : options) choice += (choice.empty() ? "" : " | ") + o;
      const auto other = decodeWith(
          window, frames_of, "public <s> = " + sentence(from, to, at, "(" + choice + ")") + ";");
      if (!other) continue;  // no alternative reaches the end: far from the audio
      const auto& w = heard->words[at];
      const int frames = std::max(1, w.last_frame - w.first_frame + 1);
      // The alternative: the heard words outside the window around what the
      // window's decode chose.
      std::string text = sentence(0, from, said.size(), "");
      text += (text.empty() ? "" : " ") + other->text;
      if (to < said.size()) text += " " + sentence(to, said.size(), said.size(), "");
      t.alternatives.push_back({text,
                                static_cast<double>(alone->acoustic - other->acoustic) / frames,
                                said[at], fsgAccepts(sentences_, words(text))});
    }
    // Whole clauses in one another's place ("hover" heard as "land", "return
    // home" as "wait and go home").
    if (matters && !said.empty())
      if (auto rival = clauseRival(audio, *heard, said, matters))
        t.alternatives.push_back(std::move(*rival));
    std::sort(t.alternatives.begin(), t.alternatives.end(),
              [](const auto& a, const auto& b) { return a.margin < b.margin; });
    return t;
  }
  const std::string& grammar() const { return grammar_; }

 private:
  static constexpr std::size_t kSamplesPerFrame = 160;  // 100 frames a second at 16 kHz
  static constexpr int kPad = 10;  // frames of what was around a window's words
  struct Word {
    std::string word;
    int first_frame = 0, last_frame = 0;
  };
  struct Decoded {
    std::string text;
    std::vector<Word> words;    ///< the words heard, fillers and silences left out
    std::int64_t acoustic = 0;  ///< the path's acoustic score, silences included
    std::int32_t score = 0;     ///< the path's whole score (higher is better)
  };

  static ps_decoder_t* decoder(const VoiceConfig& c, const std::string& options) {
    std::vector<std::string> args = {"-hmm",       c.model_dir, "-dict",
                                     c.dictionary, "-logfn",    "/dev/null"};
    std::istringstream extra(options);
    for (std::string a; extra >> a;) args.push_back(a);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    cmd_ln_t* config =
        cmd_ln_parse_r(nullptr, ps_args(), static_cast<int32>(argv.size()), argv.data(), FALSE);
    if (!config) throw TranscriberError("pocketsphinx refused its configuration");
    ps_decoder_t* ps = ps_init(config);
    cmd_ln_free_r(config);
    if (!ps) throw TranscriberError("pocketsphinx could not load " + c.model_dir);
    return ps;
  }

  static std::optional<Decoded> decode(ps_decoder_t* ps, std::span<const std::int16_t> samples) {
    if (ps_start_utt(ps) < 0) throw TranscriberError("pocketsphinx could not start decoding");
    ps_process_raw(ps, samples.data(), samples.size(), FALSE, TRUE);
    ps_end_utt(ps);
    return result(ps);
  }

  /// What the decoder heard in the utterance it last decoded.
  static std::optional<Decoded> result(ps_decoder_t* ps) {
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps, &score);
    if (!hyp || !*hyp) return std::nullopt;
    Decoded d;
    d.text = hyp;
    d.score = score;
    for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg)) {
      int32 ascr = 0, lscr = 0, lback = 0;
      ps_seg_prob(seg, &ascr, &lscr, &lback);
      d.acoustic += ascr;
      std::string w = ps_seg_word(seg);
      if (w.empty() || w[0] == '<' || w[0] == '[' || w[0] == '(') continue;  // silence, filler
      if (const std::size_t paren = w.find('('); paren != std::string::npos) w.resize(paren);
      Word word{w, 0, 0};
      ps_seg_frames(seg, &word.first_frame, &word.last_frame);
      d.words.push_back(std::move(word));
    }
    return d;
  }

  struct Frames {
    int first = 0, last = 0;  ///< inclusive, 10 ms frames of the utterance
  };

  /// The audio of frames [f0, f1] (what of them it has; empty: none).
  static std::span<const std::int16_t> samplesOf(const Audio& audio, int f0, int f1) {
    const std::size_t s0 = static_cast<std::size_t>(f0) * kSamplesPerFrame;
    const std::size_t s1 =
        std::min(audio.samples.size(), static_cast<std::size_t>(f1 + 1) * kSamplesPerFrame);
    if (s0 >= s1) return {};
    return {audio.samples.data() + s0, s1 - s0};
  }

  /// The closest whole clause of another kind that moves, decoded from the
  /// whole utterance: against one clause of any other kind when one clause
  /// that moves was heard, against any one clause that moves when more than
  /// one (or none that moves) was. None when it would not fly otherwise
  /// (`matters`) or comes nowhere near the audio (its decode does not reach
  /// the end). Its margin is per frame of the heard words it does not share.
  std::optional<Alternative> clauseRival(const Audio& audio, const Decoded& heard,
                                         const std::vector<std::string>& said,
                                         const AlternativeFilter& matters) {
    const std::string* rivals = &any_clause_;
    for (const auto& c : clauses_)
      if (fsgAccepts(c.fsg.get(), said)) {
        rivals = &c.others;
        break;
      }
    const int f0 = std::max(0, heard.words.front().first_frame - kPad);
    const int f1 = heard.words.back().last_frame + kPad;
    const auto window = samplesOf(audio, f0, f1);
    if (window.empty()) return std::nullopt;
    const Frames frames_of{f0, f1};
    std::string text;  // the words heard, as the grammar spells them
    for (const auto& w : said) text += (text.empty() ? "" : " ") + w;
    const auto alone = decodeWith(window, frames_of, "public <s> = " + text + ";");
    const auto other = alone ? decodeWith(window, frames_of, *rivals, true) : std::nullopt;
    if (!other || other->text == text || !matters(text, other->text)) return std::nullopt;
    const int frames = framesNotShared(heard.words, words(other->text));
    return Alternative{other->text,
                       static_cast<double>(alone->acoustic - other->acoustic) / std::max(1, frames),
                       "", fsgAccepts(sentences_, words(other->text))};
  }

  /// The frames of the heard words that `rival` does not share, in order (off
  /// a longest common subsequence): "take off to two meters and land" against
  /// "take off to two meters" differs in "and land" alone. All of them when
  /// it shares every one.
  static int framesNotShared(const std::vector<Word>& heard,
                             const std::vector<std::string>& rival) {
    const std::size_t n = heard.size(), m = rival.size();
    std::vector<std::vector<int>> common(n + 1, std::vector<int>(m + 1, 0));
    for (std::size_t i = n; i-- > 0;)
      for (std::size_t j = m; j-- > 0;)
        common[i][j] = heard[i].word == rival[j] ? common[i + 1][j + 1] + 1
                                                 : std::max(common[i + 1][j], common[i][j + 1]);
    int frames = 0, all = 0;
    for (std::size_t i = 0, j = 0; i < n; ++i) {
      const int length = heard[i].last_frame - heard[i].first_frame + 1;
      all += length;
      while (j < m && heard[i].word != rival[j] && common[i][j + 1] > common[i + 1][j]) ++j;
      if (j < m && heard[i].word == rival[j])
        ++j;  // shared
      else
        frames += length;
    }
    return frames > 0 ? frames : all;
  }

  /// The utterance's senone scores as the grammar's decoder wrote them to
  /// `dir` (the one file there) into senones_; empty when they cannot be read.
  void readScores(const std::filesystem::path& dir) {
    senones_.clear();
    std::error_code ec;
    for (const auto& f : std::filesystem::directory_iterator(dir, ec)) {
      std::ifstream in(f.path(), std::ios::binary);
      std::ostringstream all;
      all << in.rdbuf();
      senones_ = all.str();
    }
    // The header (text up to "endhdr\n", then the 4-byte byte-order mark),
    // then per frame the number of senones scored (all of them) and each
    // one's 16-bit score.
    const std::size_t end = senones_.find("endhdr\n");
    const std::size_t n_at = senones_.find("n_sen ");
    if (end == std::string::npos || n_at == std::string::npos || n_at > end) {
      senones_.clear();
      return;
    }
    header_ = end + 7 + 4;
    record_ = 2 + 2 * static_cast<std::size_t>(std::atoi(senones_.c_str() + n_at + 6));
    if (record_ <= 2 || senones_.size() < header_ || (senones_.size() - header_) % record_ != 0)
      senones_.clear();  // not what was expected: score each window again
  }

  /// Decodes with a one-rule grammar on the alternatives' decoder: the
  /// utterance's frames `frames` from its senone scores when they were
  /// written, else `samples` (the same stretch of audio) scored afresh.
  /// `registered`: `rule` is the name of a search made once (the clause
  /// rivals'), not a grammar.
  std::optional<Decoded> decodeWith(std::span<const std::int16_t> samples, const Frames& frames,
                                    const std::string& rule, bool registered = false) {
    const std::size_t n_frames = senones_.empty() ? 0 : (senones_.size() - header_) / record_;
    // The utterance's features end a few frames short of its audio.
    const int last = std::min(frames.last, static_cast<int>(n_frames) - 1);
    if (n_frames == 0 || frames.first < 0 || frames.first > last) {
      if (registered) {
        useSearch(check_, rule);
        return decode(check_, samples);
      }
      setGrammar(check_, rule);
      auto d = decode(check_, samples);
      unsetGrammar(check_);
      return d;
    }
    std::string window = senones_.substr(0, header_);
    window.append(senones_, header_ + static_cast<std::size_t>(frames.first) * record_,
                  static_cast<std::size_t>(last - frames.first + 1) * record_);
    FILE* fh = fmemopen(window.data(), window.size(), "rb");
    if (!fh) throw TranscriberError("could not read the senone scores back");
    if (registered)
      useSearch(replay_, rule);
    else
      setGrammar(replay_, rule);
    ps_decode_senscr(replay_, fh);
    std::fclose(fh);
    auto d = result(replay_);
    if (!registered) unsetGrammar(replay_);
    return d;
  }

  void setGrammar(ps_decoder_t* ps, const std::string& rule) {
    const std::string g = "#JSGF V1.0;\ngrammar check;\n" + rule + "\n";
    search_ = "check" + std::to_string(++checks_);
    if (ps_set_jsgf_string(ps, search_.c_str(), g.c_str()) < 0 ||
        ps_set_search(ps, search_.c_str()) < 0)
      throw TranscriberError("pocketsphinx refused a check grammar");
  }
  void unsetGrammar(ps_decoder_t* ps) { ps_unset_search(ps, search_.c_str()); }
  /// One of the searches made once (the clause rivals').
  static void useSearch(ps_decoder_t* ps, const std::string& name) {
    if (ps_set_search(ps, name.c_str()) < 0)
      throw TranscriberError("pocketsphinx has no search " + name);
  }

  /// Pronunciations the dictionary lacks and speakers use: a word's final
  /// "-or", reduced in the dictionary (ER), said in full (AO R), as in
  /// "corri-dor"; dictionaries of American English list both. Without it the
  /// decoder heard "corridor" as "corridor abort". As ("word(n)", "phones").
  static std::vector<std::pair<std::string, std::string>> fullEndings(
      const std::set<std::string>& vocabulary,
      const std::map<std::string, std::vector<std::vector<std::string>>>& pronunciations) {
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& w : vocabulary) {
      const auto p = pronunciations.find(w);
      if (w.size() < 4 || w.compare(w.size() - 2, 2, "or") != 0 || p == pronunciations.end())
        continue;
      bool reduced = true;  // every pronunciation ends in ER after another vowel
      for (const auto& phones : p->second) {
        const auto vowels = std::count_if(phones.begin(), phones.end(), [](const std::string& ph) {
          return std::string("AEIOU").find(ph.front()) != std::string::npos;
        });
        reduced = reduced && phones.size() > 2 && phones.back() == "ER" && vowels >= 2;
      }
      if (!reduced) continue;
      std::string phones;
      for (std::size_t k = 0; k + 1 < p->second.front().size(); ++k)
        phones += p->second.front()[k] + " ";
      out.emplace_back(w + "(" + std::to_string(p->second.size() + 1) + ")", phones + "AO R");
    }
    return out;
  }

  /// For each word of the grammar, the others of the grammar within `edits`
  /// phone edits of it (per phone of the longer), any pronunciation of each.
  static std::map<std::string, std::set<std::string>> soundAlikes(
      const std::set<std::string>& vocabulary,
      const std::map<std::string, std::vector<std::vector<std::string>>>& pronunciations,
      double edits) {
    std::map<std::string, std::set<std::string>> out;
    for (const auto& a : vocabulary)
      for (const auto& b : vocabulary) {
        if (a == b) continue;
        const auto pa = pronunciations.find(a), pb = pronunciations.find(b);
        if (pa == pronunciations.end() || pb == pronunciations.end()) continue;
        double closest = 1e9;  // edits per phone, the closest pronunciations
        for (const auto& x : pa->second)
          for (const auto& y : pb->second)
            closest = std::min(
                closest, phoneEdits(x, y) / static_cast<double>(std::max(x.size(), y.size())));
        // Homophones (no edit) only the grammar tells apart, not the audio.
        if (closest > 0.0 && closest <= edits) out[a].insert(b);
      }
    return out;
  }

  std::string grammar_;
  std::map<std::string, std::set<std::string>> sound_alikes_, classes_;
  struct Free {
    void operator()(ps_decoder_t* ps) const { ps_free(ps); }
  };
  // Owned, so that a constructor that throws half way frees what it made.
  struct Warped {
    std::unique_ptr<ps_decoder_t, Free> ps;      ///< the grammar's decoder; writes the scores
    std::unique_ptr<ps_decoder_t, Free> check;   ///< the close alternatives' from audio
    std::unique_ptr<ps_decoder_t, Free> replay;  ///< ... from the utterance's scores
    std::filesystem::path scores_dir;            ///< where `ps` writes them
  };
  std::vector<Warped> warped_;  ///< one for each of voice.vtln_warps
  struct FreeLogmath {
    void operator()(logmath_t* l) const { logmath_free(l); }
  };
  struct FreeJsgf {
    void operator()(jsgf_t* j) const { jsgf_grammar_free(j); }
  };
  struct FreeFsg {
    void operator()(fsg_model_t* f) const { fsg_model_free(f); }
  };
  std::unique_ptr<logmath_t, FreeLogmath> lmath_;  ///< the clause graphs' (freed after them)
  struct Clause {
    std::unique_ptr<jsgf_t, FreeJsgf> jsgf;
    std::unique_ptr<fsg_model_t, FreeFsg> fsg;  ///< one clause of this kind
    std::string others;  ///< the search for one clause of any other kind that moves
  };
  std::vector<Clause> clauses_;       ///< one for each of kMotionClauses
  std::string any_clause_;            ///< the search for one clause of any kind that moves
  fsg_model_t* sentences_ = nullptr;  ///< the grammar as the decoder reads it (warped_ owns it)
  ps_decoder_t* check_ = nullptr;     ///< the utterance's warp's alternatives decoder
  ps_decoder_t* replay_ = nullptr;    ///< ... reading its senone scores
  std::uint64_t checks_ = 0;
  std::string search_;  ///< the one-rule grammar set now
  /// The directory of the score files, removed with the transcriber (or when
  /// its constructor throws).
  struct TempDir {
    std::filesystem::path path;
    TempDir() = default;
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    ~TempDir() {
      std::error_code ec;
      if (!path.empty()) std::filesystem::remove_all(path, ec);
    }
  } senone_dir_;
  std::string senones_;  ///< the utterance's senone scores, as written (empty: none)
  std::size_t header_ = 0, record_ = 0;  ///< their header's length, one frame's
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
  using Transcriber::hear;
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
  // (A kind of clause that moves is one of kMotionClauses too.)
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

bool grammarAccepts(const std::string& grammar, const std::string& text) {
  jsgf_t* jsgf = jsgf_parse_string(grammar.c_str(), nullptr);
  if (!jsgf) throw TranscriberError("pocketsphinx could not read the grammar");
  jsgf_rule_t* rule = jsgf_get_public_rule(jsgf);
  logmath_t* lmath = logmath_init(1.0001, 0, 0);
  fsg_model_t* fsg = rule ? jsgf_build_fsg(jsgf, rule, lmath, 1.0) : nullptr;
  const bool ok = fsg && fsgAccepts(fsg, words(text));
  if (fsg) fsg_model_free(fsg);
  logmath_free(lmath);
  jsgf_grammar_free(jsgf);
  if (!rule) throw TranscriberError("the grammar has no public rule");
  return ok;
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
