#pragma once
// The words of the builtin interpreter and of the voice grammar, read from
// skills/lexicon.json (compiled in): concepts and their phrases, fillers,
// connectives, numbers, units, and the words a place may be called by.
// docs/interpreter.md describes the file.

#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace sf::skills {

/// A run of words read as one token: "@takeoff", "%left", "~" (a filler),
/// "^after" (a connective), "?where" (a question), "#circle" (a shape),
/// "$slow" (a speed), "=altitude" (a word for height), "!yes" / "!no" (an
/// answer to a question). Words no phrase covers stay as they are.
struct Token {
  std::string kind;  ///< "@", "%", "~", "^", "?", "#", "$", "=", "!", or "" for a plain word
  std::string name;  ///< the concept ("takeoff"), or the word itself
  std::string said;  ///< the words it stood for
  bool is(std::string_view k, std::string_view n) const { return kind == k && name == n; }
};

struct Unit {
  std::string name;  ///< "m", "s", "deg", "m/s", "min"
  double scale = 1.0;
  std::string base;  ///< what it is converted to: "m" for "cm" and "ft", "s" for "min"
};

class Lexicon {
 public:
  /// Parses a lexicon document; throws std::runtime_error on a malformed one.
  explicit Lexicon(std::string_view json_text);

  /// Words to tokens, longest phrase first, left to right.
  std::vector<Token> tokens(const std::vector<std::string>& words) const;

  /// The place words of a request or of a landmark's name and description, each
  /// group read as its first member, the ignored ones left out.
  std::vector<std::string> placeWords(const std::vector<std::string>& words) const;

  const std::map<std::string, int>& numbers() const { return numbers_; }
  const std::map<std::string, int>& tens() const { return tens_; }
  const std::map<std::string, int>& times() const { return times_; }
  /// Every spelling of a unit ("metres", "feet", "min") → the unit.
  const std::map<std::string, Unit>& unitWords() const { return unit_words_; }
  const std::map<std::string, double>& headings() const { return headings_; }
  double speed(const std::string& name) const;

  /// The phrases of a table ("concepts", "directions", "questions", "shapes",
  /// "fillers", "connectives", "speeds") and name, for the voice grammar.
  std::vector<std::string> phrases(const std::string& table, const std::string& name) const;

 private:
  struct Entry {
    std::vector<std::string> words;
    Token token;
  };
  std::vector<Entry> entries_;                                                  ///< longest first
  std::vector<std::pair<std::vector<std::string>, std::string>> place_groups_;  ///< longest first
  std::vector<std::vector<std::string>> place_ignore_;
  std::map<std::string, int> numbers_, tens_, times_;
  std::map<std::string, Unit> unit_words_;
  std::map<std::string, double> headings_, speeds_;
  std::map<std::string, std::vector<std::string>> phrases_;  ///< "table/name" → phrases
};

/// The lexicon compiled in from skills/lexicon.json.
const Lexicon& lexicon();

/// The compiled-in text of skills/lexicon.json.
const std::string& lexiconJson();

}  // namespace sf::skills
