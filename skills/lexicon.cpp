#include "skills/lexicon.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace sf::skills {

using nlohmann::json;

namespace {

std::vector<std::string> splitWords(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool startsAt(const std::vector<std::string>& words, std::size_t i,
              const std::vector<std::string>& phrase) {
  if (phrase.empty() || i + phrase.size() > words.size()) return false;
  return std::equal(phrase.begin(), phrase.end(), words.begin() + static_cast<long>(i));
}

std::string joined(const std::vector<std::string>& w, std::size_t from, std::size_t n) {
  std::string s;
  for (std::size_t k = from; k < from + n; ++k) s += (s.empty() ? "" : " ") + w[k];
  return s;
}

const json& need(const json& doc, const char* key) {
  if (!doc.contains(key)) throw std::runtime_error(std::string("lexicon: no \"") + key + "\"");
  return doc.at(key);
}

}  // namespace

Lexicon::Lexicon(std::string_view json_text) {
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("lexicon: ") + e.what());
  }
  auto add = [&](const std::string& kind, const std::string& table, const std::string& name,
                 const json& list) {
    for (const auto& p : list) {
      const std::string phrase = p.get<std::string>();
      entries_.push_back({splitWords(phrase), {kind, name, phrase}});
      phrases_[table + "/" + name].push_back(phrase);
    }
  };
  add("~", "fillers", "filler", need(doc, "fillers"));
  for (const auto& [name, list] : need(doc, "connectives").items())
    add("^", "connectives", name, list);
  for (const auto& [name, list] : need(doc, "concepts").items()) add("@", "concepts", name, list);
  for (const auto& [name, list] : need(doc, "answers").items()) add("!", "answers", name, list);
  for (const auto& [name, list] : need(doc, "directions").items())
    add("%", "directions", name, list);
  for (const auto& [name, list] : need(doc, "questions").items()) add("?", "questions", name, list);
  for (const auto& [name, list] : need(doc, "shapes").items()) add("#", "shapes", name, list);
  add("=", "altitude", "altitude", need(doc, "altitude_words"));
  for (const auto& [name, s] : need(doc, "speeds").items()) {
    add("$", "speeds", name, need(s, "words"));
    speeds_[name] = need(s, "mps").get<double>();
  }
  // Longest first; a phrase listed twice keeps its first table (fillers last
  // among equals, so "right now" is not read as a direction).
  std::stable_sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) {
    if (a.words.size() != b.words.size()) return a.words.size() > b.words.size();
    return (a.token.kind != "~") && (b.token.kind == "~");
  });
  if (doc.contains("voice"))
    for (const auto& w : need(doc["voice"], "leave_out"))
      phrases_["voice/leave_out"].push_back(w.get<std::string>());
  for (const auto& [w, v] : need(doc, "numbers").items()) numbers_[w] = v.get<int>();
  for (const auto& [w, v] : need(doc, "tens").items()) tens_[w] = v.get<int>();
  for (const auto& [w, v] : need(doc, "times").items()) times_[w] = v.get<int>();
  for (const auto& [w, v] : need(doc, "headings").items()) headings_[w] = v.get<double>();
  for (const auto& [name, u] : need(doc, "units").items()) {
    const double scale = need(u, "scale").get<double>();
    std::string base = name;
    if (name == "cm" || name == "mm" || name == "ft" || name == "in" || name == "yd") base = "m";
    if (name == "min") base = "s";
    for (const auto& w : need(u, "words")) unit_words_[w.get<std::string>()] = {name, scale, base};
  }
  const json& places = need(doc, "place_words");
  for (const auto& g : need(places, "groups")) {
    if (!g.is_array() || g.empty()) throw std::runtime_error("lexicon: an empty place group");
    const std::string canonical = g[0].get<std::string>();
    for (const auto& w : g) place_groups_.push_back({splitWords(w.get<std::string>()), canonical});
  }
  std::stable_sort(place_groups_.begin(), place_groups_.end(),
                   [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
  for (const auto& w : need(places, "ignore")) place_ignore_.push_back(splitWords(w));
  std::stable_sort(place_ignore_.begin(), place_ignore_.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
}

std::vector<Token> Lexicon::tokens(const std::vector<std::string>& words) const {
  std::vector<Token> out;
  for (std::size_t i = 0; i < words.size();) {
    const Entry* hit = nullptr;
    for (const Entry& e : entries_)
      if (startsAt(words, i, e.words)) {
        hit = &e;
        break;
      }
    if (hit) {
      Token t = hit->token;
      t.said = joined(words, i, hit->words.size());
      out.push_back(std::move(t));
      i += hit->words.size();
    } else {
      out.push_back({"", words[i], words[i]});
      ++i;
    }
  }
  return out;
}

std::vector<std::string> Lexicon::placeWords(const std::vector<std::string>& words) const {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < words.size();) {
    bool done = false;
    // A group's phrase and an ignored phrase: the longer one wins.
    std::size_t group_len = 0, ignore_len = 0;
    const std::string* canonical = nullptr;
    for (const auto& [phrase, c] : place_groups_)
      if (startsAt(words, i, phrase)) {
        group_len = phrase.size();
        canonical = &c;
        break;
      }
    for (const auto& phrase : place_ignore_)
      if (startsAt(words, i, phrase)) {
        ignore_len = phrase.size();
        break;
      }
    if (ignore_len > group_len) {
      i += ignore_len;
      done = true;
    } else if (canonical) {
      for (const auto& w : splitWords(*canonical)) out.push_back(w);
      i += group_len;
      done = true;
    }
    if (!done) out.push_back(words[i++]);
  }
  return out;
}

double Lexicon::speed(const std::string& name) const {
  const auto it = speeds_.find(name);
  return it == speeds_.end() ? 0.0 : it->second;
}

std::vector<std::string> Lexicon::phrases(const std::string& table, const std::string& name) const {
  const auto it = phrases_.find(table + "/" + name);
  return it == phrases_.end() ? std::vector<std::string>{} : it->second;
}

const Lexicon& lexicon() {
  static const Lexicon l(lexiconJson());
  return l;
}

}  // namespace sf::skills
