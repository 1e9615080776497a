#include "skills/interpreter.hpp"

#include "skills/feedback.hpp"
#include "skills/lexicon.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>

namespace sf::skills {

using nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmtNum(double v) {
  std::ostringstream o;
  o << std::round(v * 1000.0) / 1000.0;
  return o.str();
}

double round2(double v) {
  return std::round(v * 100.0) / 100.0;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string join(const std::vector<std::string>& w) {
  std::string s;
  for (const auto& x : w) s += (s.empty() ? "" : " ") + x;
  return s;
}

std::optional<double> numberOf(const std::string& w) {
  static const std::regex number(R"(-?\d+(\.\d+)?)");
  if (w.empty() || !std::regex_match(w, number)) return std::nullopt;
  return std::stod(w);
}

bool isNumberWord(const Lexicon& lx, const std::string& w) {
  return lx.numbers().count(w) || lx.tens().count(w) || w == "hundred";
}

/// Number words to digits, in a word list ("one and a half" → "1.5").
std::vector<std::string> numbersToDigits(const std::vector<std::string>& in) {
  const Lexicon& lx = lexicon();
  const auto& units = lx.unitWords();
  std::vector<std::string> out;
  for (std::size_t i = 0; i < in.size();) {
    const std::string& w = in[i];
    // "twice"; "once" only where it ends a clause ("go forward 1 m once"),
    // not as "once you have taken off".
    if (const auto t = lx.times().find(w); t != lx.times().end()) {
      const bool ends = i + 1 == in.size() || in[i + 1] == "," || in[i + 1] == "and" ||
                        in[i + 1] == "then" || in[i + 1] == "more";
      if (w != "once" || ends) {
        out.push_back(std::to_string(t->second));
        out.push_back("times");
        ++i;
        continue;
      }
    }
    if (w == "couple" && !out.empty() && out.back() == "a") {
      out.back() = "2";
      i += (i + 1 < in.size() && in[i + 1] == "of") ? 2 : 1;
      continue;
    }
    if (w == "half" && i + 1 < in.size() && (in[i + 1] == "a" || in[i + 1] == "an")) {
      out.push_back("0.5");
      i += 2;
      continue;
    }
    if ((w == "a" || w == "an") && i + 1 < in.size() && in[i + 1] == "half") {
      // "a meter and a half", "two minutes and a half": a half more of the unit.
      const std::size_t n = out.size();
      if (n >= 3 && out[n - 1] == "and" && units.count(out[n - 2]) && numberOf(out[n - 3])) {
        out[n - 3] = fmtNum(*numberOf(out[n - 3]) + 0.5);
        out.pop_back();
      } else {
        out.push_back("0.5");
      }
      i += 2;
      continue;
    }
    // "another meter": one more; "another 2 meters", "2 more meters": the number.
    if (w == "another" && i + 1 < in.size()) {
      if (units.count(in[i + 1]) && in[i + 1].size() > 2) {
        out.push_back("1");
        ++i;
        continue;
      }
      if (numberOf(in[i + 1]) || isNumberWord(lx, in[i + 1]) || in[i + 1] == "half" ||
          (i + 2 < in.size() && (in[i + 1] == "a" || in[i + 1] == "an") &&
           (in[i + 2] == "half" || in[i + 2] == "couple"))) {
        ++i;
        continue;
      }
    }
    if (w == "more" && !out.empty() && numberOf(out.back()) && i + 1 < in.size() &&
        units.count(in[i + 1])) {
      ++i;
      continue;
    }
    // "a few seconds": three; a few metres is not a distance to fly.
    if (w == "few" && !out.empty() && out.back() == "a" && i + 1 < in.size() &&
        units.count(in[i + 1]) && units.at(in[i + 1]).base == "s") {
      out.back() = "3";
      ++i;
      continue;
    }
    // "a meter", "a minute": one of it ("a m" and "a s" are not units).
    if ((w == "a" || w == "an") && i + 1 < in.size() && units.count(in[i + 1]) &&
        in[i + 1].size() > 2) {
      out.push_back("1");
      ++i;
      continue;
    }
    const auto digits = numberOf(w);
    if (!digits && !isNumberWord(lx, w)) {
      out.push_back(w);
      ++i;
      continue;
    }
    double value = 0.0;
    if (digits) {
      value = *digits;
      ++i;
    } else {
      int total = 0;
      while (i < in.size() && isNumberWord(lx, in[i])) {
        if (lx.tens().count(in[i]))
          total += lx.tens().at(in[i]);
        else if (lx.numbers().count(in[i]))
          total += lx.numbers().at(in[i]);
        else
          total = std::max(1, total) * 100;
        ++i;
      }
      value = total;
      if (i + 1 < in.size() && in[i] == "point" && lx.numbers().count(in[i + 1])) {
        ++i;
        std::string dec;
        while (i < in.size() && lx.numbers().count(in[i]) && lx.numbers().at(in[i]) < 10)
          dec += std::to_string(lx.numbers().at(in[i++]));
        value += std::stod("0." + dec);
      }
    }
    if (i + 2 < in.size() && in[i] == "and" && in[i + 1] == "a" && in[i + 2] == "half") {
      value += 0.5;
      i += 3;
    }
    out.push_back(fmtNum(value));
  }
  return out;
}

/// Units after numbers to the base units (m, s, deg, m/s), converted.
std::vector<std::string> normalizeUnits(const std::vector<std::string>& in) {
  const auto& units = lexicon().unitWords();
  static const std::set<std::string> per = {"per", "a", "an", "each", "every"};
  std::vector<std::string> out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const auto u = units.find(in[i]);
    if (u == units.end()) {
      out.push_back(in[i]);
      continue;
    }
    Unit unit = u->second;
    std::size_t used = 1;
    // "meters per second", "m a second": a speed.
    if (unit.base == "m" && i + 2 < in.size() && per.count(in[i + 1]) && units.count(in[i + 2]) &&
        units.at(in[i + 2]).name == "s") {
      unit = {"m/s", unit.scale, "m/s"};
      used = 3;
    }
    const auto value = out.empty() ? std::nullopt : numberOf(out.back());
    if (value) out.back() = fmtNum(*value * unit.scale);
    out.push_back(value ? unit.base : unit.name);
    i += used - 1;
  }
  return out;
}

std::string replaceAll(const std::string& s, const std::regex& re, const std::string& with) {
  return std::regex_replace(s, re, with);
}

// ------------------------------------------------------------- the grammar

/// A clause: the tokens of one request part, fillers left out.
using Tokens = std::vector<Token>;

/// Matches a rule's pattern against a whole clause. Elements, space separated:
/// "@go" (a concept), "%" (any direction, captured), "%left", "?where", "#"
/// (any shape, captured), "$" (a speed), "N" (a number, captured), "W" (any one
/// token, captured), "word", "a|b" (either word), "[x]" (x optional), "*" (the
/// rest, captured, maybe empty) and "+" (the rest, at least one token).
class Pattern {
 public:
  explicit Pattern(const std::string& p) : el_(split(p)) {}
  bool match(const Tokens& t, std::vector<std::string>& caps) const {
    caps.clear();
    return at(t, 0, 0, caps);
  }

 private:
  static bool one(const std::string& e, const Token& tok, std::vector<std::string>& caps) {
    if (e == "N") {
      if (!tok.kind.empty() || !numberOf(tok.name)) return false;
      caps.push_back(tok.name);
      return true;
    }
    if (e == "W") {
      caps.push_back(tok.said);
      return true;
    }
    if (e.find('|') != std::string::npos) {
      std::istringstream in(e);
      for (std::string alt; std::getline(in, alt, '|');)
        if (one(alt, tok, caps)) return true;
      return false;
    }
    const char k = e[0];
    if (k == '@' || k == '%' || k == '?' || k == '#' || k == '$') {
      if (tok.kind != std::string(1, k)) return false;
      if (e.size() == 1) {
        caps.push_back(tok.name);
        return true;
      }
      return tok.name == e.substr(1);
    }
    return tok.kind.empty() && tok.name == e;
  }
  bool at(const Tokens& t, std::size_t ti, std::size_t ei, std::vector<std::string>& caps) const {
    if (ei == el_.size()) return ti == t.size();
    const std::string& e = el_[ei];
    if (e == "*" || e == "+") {
      if (e == "+" && ti >= t.size()) return false;
      std::string rest;
      for (std::size_t k = ti; k < t.size(); ++k) rest += (rest.empty() ? "" : " ") + t[k].said;
      caps.push_back(rest);
      return true;
    }
    const std::size_t mark = caps.size();
    if (e.size() > 2 && e.front() == '[' && e.back() == ']') {
      if (ti < t.size() && one(e.substr(1, e.size() - 2), t[ti], caps) &&
          at(t, ti + 1, ei + 1, caps))
        return true;
      caps.resize(mark);
      return at(t, ti, ei + 1, caps);
    }
    if (ti < t.size() && one(e, t[ti], caps) && at(t, ti + 1, ei + 1, caps)) return true;
    caps.resize(mark);
    return false;
  }
  std::vector<std::string> el_;
};

std::vector<std::string> wordsOf(const std::string& s) {
  std::string t = s;
  for (char& c : t)
    if (c == '_' || c == ',' || c == '.') c = ' ';
  return split(t);
}

std::string headingText(double yaw_rad) {
  const double d = std::remainder(yaw_rad / kDeg, 360.0);
  if (std::abs(d) < 1.0) return "+x";
  if (std::abs(d - 90.0) < 1.0) return "+y";
  if (std::abs(std::abs(d) - 180.0) < 1.0) return "-x";
  if (std::abs(d + 90.0) < 1.0) return "-y";
  return "heading " + fmtNum(std::round(d)) + "°";
}

struct Builder {
  const WorldInfo& world;
  VehicleSnapshot v;            ///< the dry run: where the vehicle is as the steps go on
  const VehicleSnapshot start;  ///< where it was when asked
  json steps = json::array();
  std::string problem;  ///< why a clause could not be read
  std::vector<std::string> notes;
  std::vector<std::string> left_out;  ///< Interpretation::left_out
  std::string answer;                 ///< a question answered in words
  bool stop = false, help = false, is_question = false;
  int counter = 0;
  double speed = 0.0;
  std::string clause_said;          ///< the clause being read, as said
  std::vector<double> move_frames;  ///< the headings "forward" was taken in, in order

  Builder(const WorldInfo& w, const VehicleSnapshot& s) : world(w), v(s), start(s) {}

  static bool needsFlight(const std::string& skill) {
    return skill == "goto" || skill == "move" || skill == "turn" || skill == "hover" ||
           skill == "scan" || skill == "fly_path" || skill == "return_home";
  }

  /// A motion asked for while landed takes off first, at the default height.
  void ensureFlying() {
    if (v.flying) return;
    notes.push_back("I am on the ground, so I will take off first");
    add({{"skill", "takeoff"}});
  }

  void add(json step) {
    const std::string skill = step["skill"].get<std::string>();
    if (skill == "takeoff" && v.flying) {
      notes.push_back("I am already flying, at " + fmtNum(round2(v.position_m.z())) + " m");
      left_out.push_back("a take-off while flying");
      return;
    }
    // "come back and land": return_home lands; so does "come back and land
    // where you started" (home said twice is one return).
    if ((skill == "land" || skill == "return_home") && !steps.empty() &&
        steps.back().value("skill", "") == "return_home")
      return;
    if (skill == "land" && !v.flying) {
      notes.push_back("I am already on the ground");
      left_out.push_back("a landing on the ground");
      return;
    }
    if (needsFlight(skill)) ensureFlying();
    if ((skill == "move" || skill == "fly_path") && speed > 0 && !step.contains("speed_mps"))
      step["speed_mps"] = speed;
    if (skill == "goto" && speed > 0) step["speed_mps"] = speed;
    Step st{skill, step, ""};
    st.args.erase("skill");
    // Defaults the dry run needs.
    if (st.skill == "fly_path" && !st.args.contains("loop")) st.args["loop"] = 1;
    if (st.skill == "hover" && !st.args.contains("duration_s")) st.args["duration_s"] = 5.0;
    if (st.skill == "scan" && !st.args.contains("sweep_deg")) st.args["sweep_deg"] = 360.0;
    if (st.skill == "takeoff" && !st.args.contains("altitude_m")) st.args["altitude_m"] = 1.2;
    if (st.skill != "report" && st.skill != "detect" && st.skill != "count" &&
        (v.flying || st.skill == "takeoff")) {
      const bool ok = st.skill != "goto" || st.args.contains("landmark") || st.args.contains("x_m");
      if (ok) expectedDuration(st, world, v);
    }
    steps.push_back(std::move(step));
  }

  /// A named place from words ("the end of the corridor", "the far side of
  /// the hall"): the landmark whose name, or else name and description, holds
  /// every place word said (docs/interpreter.md).
  const Landmark* place(const std::string& phrase, std::string* said, bool* ambiguous = nullptr) {
    const Lexicon& lx = lexicon();
    *said = phrase;
    std::vector<std::string> ws = wordsOf(phrase);
    static const std::set<std::string> lead = {
        "near",    "next",   "beside", "close", "by", "around", "to",   "at",
        "towards", "toward", "into",   "over",  "in", "up",     "down", "along"};
    while (!ws.empty() && lead.count(ws.front())) ws.erase(ws.begin());
    if (ws.size() >= 2 && ws[0] == "front" && ws[1] == "of") ws.erase(ws.begin(), ws.begin() + 2);
    const auto want_v = lx.placeWords(ws);
    const std::set<std::string> want(want_v.begin(), want_v.end());
    if (want.empty()) return nullptr;
    struct Score {
      bool exact = false, covered = false, named = false;
      std::size_t shared = 0;
      auto key() const { return std::make_tuple(exact, covered, named, shared); }
    };
    const Landmark* best = nullptr;
    Score best_score;
    bool tie = false;
    for (const auto& l : world.landmarks) {
      const auto n_v = lx.placeWords(wordsOf(l.name));
      const std::set<std::string> name(n_v.begin(), n_v.end());
      // Read as a request is ("the two walkers" is "the 2 walkers").
      auto d_v = lx.placeWords(wordsOf(normalizeRequest(l.description)));
      std::set<std::string> all(d_v.begin(), d_v.end());
      all.insert(name.begin(), name.end());
      Score s;
      s.exact = name == want;
      s.covered = std::includes(all.begin(), all.end(), want.begin(), want.end());
      s.named = !name.empty() && std::includes(want.begin(), want.end(), name.begin(), name.end());
      for (const auto& w : want) s.shared += name.count(w);
      // A name said with more words than it explains ("the wall to the other
      // side") is not that place, unless the rest only says the area.
      if (s.named && !s.covered) {
        for (const auto& w : want)
          if (!name.count(w) && w != "corridor") s.named = false;
      }
      if (!s.covered && !s.named) continue;
      if (!best || s.key() > best_score.key()) {
        best = &l;
        best_score = s;
        tie = false;
      } else if (s.key() == best_score.key()) {
        tie = true;
      }
    }
    if (ambiguous) *ambiguous = tie;
    return tie ? nullptr : best;
  }

  std::string knownPlaces() const {
    std::string s;
    for (std::size_t i = 0; i < world.landmarks.size(); ++i) {
      // "the wall" is listed as "wall"; "behind the wall" stays whole.
      std::string n = placeName(world.landmarks[i].name);
      if (n.rfind("the ", 0) == 0) n = n.substr(4);
      s += (i == 0 ? "" : i + 1 == world.landmarks.size() ? " and " : ", ") + n;
    }
    return s;
  }

  bool unknownPlace(const std::string& said) {
    bool ambiguous = false;
    std::string dummy;
    place(said, &dummy, &ambiguous);
    problem = ambiguous
                  ? "\"" + said + "\" could be more than one place here: " + knownPlaces() +
                        ". Which one?"
                  : "I don't know a place called \"" + said + "\" here. The places I know are " +
                        knownPlaces() + ", or give coordinates like \"fly to 3, 1\".";
    return false;
  }

  /// Coordinates ("xyz 3 1 1.5", "x 3 y 1") → goto fields.
  static bool coordinates(const std::string& phrase, json& step) {
    std::smatch m;
    static const std::regex xyz(
        R"(^(?:xyz |coordinates? |position |point )?(-?[\d.]+) (-?[\d.]+)(?: (-?[\d.]+))?(?: m)?$)");
    static const std::regex named(
        R"(^(?:coordinates? |position |point )?x (-?[\d.]+)(?: m)? y (-?[\d.]+)(?: m)?(?: z (-?[\d.]+))?(?: m)?$)");
    if (std::regex_match(phrase, m, xyz) || std::regex_match(phrase, m, named)) {
      step["x_m"] = std::stod(m[1].str());
      step["y_m"] = std::stod(m[2].str());
      if (m[3].matched) step["z_m"] = std::stod(m[3].str());
      return true;
    }
    return false;
  }

  /// Where the request began, at a flying height: "go back to where you started".
  json origin() const {
    const double z = start.flying ? start.position_m.z() : std::max(1.2, world.min_altitude_m);
    return {{"x_m", round2(start.position_m.x())},
            {"y_m", round2(start.position_m.y())},
            {"z_m", round2(z)}};
  }

  /// Where the vehicle took off (or takes off, landed), at a flying height:
  /// "fly back to where you took off". Flown to, not landed at (that is
  /// "return to the launch point", a return home).
  json launchPoint() const {
    const Eigen::Vector3d p = start.flying ? start.home_m : start.position_m;
    const double z = start.flying ? start.position_m.z() : std::max(1.2, world.min_altitude_m);
    return {{"x_m", round2(p.x())}, {"y_m", round2(p.y())}, {"z_m", round2(z)}};
  }

  /// A target: coordinates, a landmark, where the request began, where the
  /// vehicle took off, or home.
  bool target(const std::string& phrase, json& step) {
    if (coordinates(phrase, step)) return true;
    const Tokens t = lexicon().tokens(split(phrase));
    if (std::any_of(t.begin(), t.end(), [](const Token& k) { return k.is("@", "origin"); })) {
      step.update(origin());
      return true;
    }
    if (std::any_of(t.begin(), t.end(), [](const Token& k) { return k.is("@", "launch_point"); })) {
      step.update(launchPoint());
      return true;
    }
    std::string said;
    if (const Landmark* l = place(phrase, &said)) {
      step["landmark"] = l->name;
      return true;
    }
    return unknownPlace(said);
  }

  bool gotoPhrase(const std::string& phrase) {
    static const std::set<std::string> home = {"home", "base", "launch", "the base", "your base"};
    if (home.count(phrase) && !world.findLandmark("home")) {
      add({{"skill", "return_home"}});
      return true;
    }
    if (viaPhrase(phrase)) return true;
    json step = {{"skill", "goto"}};
    if (!target(phrase, step)) return false;
    add(step);
    return true;
  }

  /// "through the opening to the far end", "to the far end via the door": a
  /// place on the way, then the goal, when both are places of this world.
  bool viaPhrase(const std::string& phrase) {
    static const std::set<std::string> via = {"through", "via"};
    static const std::set<std::string> to = {"to", "towards", "toward", "into", "onto"};
    const std::vector<std::string> w = wordsOf(phrase);
    std::string first, then;
    if (!w.empty() && via.count(w[0])) {
      const auto k =
          std::find_if(w.begin() + 1, w.end(), [&](const auto& x) { return to.count(x); });
      if (k == w.end()) return false;
      first = join({w.begin() + 1, k});
      then = join({k + 1, w.end()});
    } else {
      const auto k = std::find_if(w.begin(), w.end(), [&](const auto& x) { return via.count(x); });
      if (k == w.begin() || k == w.end()) return false;
      then = join({w.begin(), k});
      first = join({k + 1, w.end()});
    }
    std::string said;
    bool tie_a = false, tie_b = false;
    const Landmark* a = place(first, &said, &tie_a);
    const Landmark* b = place(then, &said, &tie_b);
    if (!a || !b || tie_a || tie_b || a == b) return false;
    add({{"skill", "goto"}, {"landmark", a->name}});
    add({{"skill", "goto"}, {"landmark", b->name}});
    return true;
  }

  void move(const std::string& dir, double distance) {
    json s = {{"skill", "move"}, {"direction", dir}, {"distance_m", distance}};
    ensureFlying();
    if (dir != "up" && dir != "down") {
      const double h = std::round(std::remainder(v.yaw_rad / kDeg, 360.0) * 10.0) / 10.0;
      s["heading_deg"] = h == -180.0 ? 180.0 : h;
      move_frames.push_back(v.yaw_rad);
    }
    add(s);
  }

  /// A shape as a waypoint polygon from here, drawn forward then to the left
  /// (or right), ending where it began.
  void shape(const std::vector<Eigen::Vector2d>& corners, bool right, int loops) {
    ensureFlying();
    const Eigen::Vector3d p0 = v.position_m;
    const Eigen::Vector3d fwd(std::cos(v.yaw_rad), std::sin(v.yaw_rad), 0.0);
    const Eigen::Vector3d left = (right ? -1.0 : 1.0) * Eigen::Vector3d(-fwd.y(), fwd.x(), 0.0);
    json wps = json::array();
    for (const Eigen::Vector2d& c : corners) {
      const Eigen::Vector3d p = p0 + c.x() * fwd + c.y() * left;
      wps.push_back({{"x_m", round2(p.x())}, {"y_m", round2(p.y())}, {"z_m", round2(p.z())}});
    }
    move_frames.push_back(v.yaw_rad);
    add({{"skill", "fly_path"}, {"waypoints", wps}, {"loop", std::max(1, loops)}});
  }

  /// The look round before a count or a detect, unless the step before was
  /// one ("have a look around and count the people": one scan).
  void scanFirst() {
    if (!v.flying) return;
    if (!steps.empty() && steps.back().value("skill", "") == "scan") return;
    add({{"skill", "scan"}});
  }

  void countAndReport(const std::string& where_text, const Landmark* near, bool scan_first) {
    if (scan_first) scanFirst();
    const std::string name = counter++ == 0 ? "people" : "people" + std::to_string(counter);
    json c = {{"skill", "count"}, {"class", "person"}, {"as", name}};
    if (near) c["near"] = near->name;
    add(c);
    add({{"skill", "report"}, {"text", "People" + where_text + ": {" + name + "}."}});
  }

  /// "climb to 2 m": the take-off's height right after one, a take-off when
  /// landed, else a climb or descent where the vehicle is.
  void climbTo(double z) {
    if (!steps.empty() && steps.back()["skill"] == "takeoff") {
      steps.back()["altitude_m"] = z;
      v.position_m.z() = z;
      return;
    }
    if (!v.flying) {
      add({{"skill", "takeoff"}, {"altitude_m", z}});
      return;
    }
    add({{"skill", "goto"}, {"x_m", v.position_m.x()}, {"y_m", v.position_m.y()}, {"z_m", z}});
  }

  bool clause(Tokens c, int& repeat);
  bool shapeClause(const Tokens& c, const std::string& kind, int repeat);
  bool answerQuestion(const Tokens& c);
};

/// The number before a unit in a clause ("with 2 m sides": 2), the first such.
std::optional<double> amount(const Tokens& c, const std::string& unit, std::size_t from = 0) {
  for (std::size_t i = from; i + 1 < c.size(); ++i)
    if (c[i].kind.empty() && numberOf(c[i].name) && c[i + 1].kind.empty() && c[i + 1].name == unit)
      return numberOf(c[i].name);
  return std::nullopt;
}

bool has(const Tokens& c, std::string_view kind, std::string_view name) {
  return std::any_of(c.begin(), c.end(), [&](const Token& t) { return t.is(kind, name); });
}
bool hasWord(const Tokens& c, std::string_view w) {
  return has(c, "", w);
}

std::string saidFrom(const Tokens& c, std::size_t from) {
  std::string s;
  for (std::size_t i = from; i < c.size(); ++i) s += (s.empty() ? "" : " ") + c[i].said;
  return s;
}

bool Builder::shapeClause(const Tokens& c, const std::string& kind, int repeat) {
  const bool right = has(c, "%", "right");
  if (kind == "back_and_forth") {
    // "back and forth between A and B", "patrol between A and B 3 times".
    const auto between =
        std::find_if(c.begin(), c.end(), [](const Token& t) { return t.is("", "between"); });
    if (between != c.end()) {
      const std::string rest = saidFrom(c, static_cast<std::size_t>(between - c.begin()) + 1);
      const std::size_t amp = rest.find(" & ");
      if (amp == std::string::npos) {
        problem =
            "Between which two places? Say for example \"patrol between the start and " +
            std::string(world.landmarks.empty() ? "3, 1" : placeName(world.landmarks.back().name)) +
            "\".";
        return false;
      }
      json wps = json::array();
      for (const std::string& part : {rest.substr(0, amp), rest.substr(amp + 3)}) {
        json wp;
        if (!target(part, wp)) return false;
        wps.push_back(wp);
      }
      ensureFlying();
      add({{"skill", "fly_path"}, {"waypoints", wps}, {"loop", std::max(1, repeat)}});
      return true;
    }
    const auto d = amount(c, "m");
    if (!d) {
      problem =
          "Back and forth between which places, or how far? Say for example \"fly back and "
          "forth 3 meters\".";
      return false;
    }
    std::string dir = "forward";
    for (const auto& t : c)
      if (t.kind == "%" && t.name != "back" && t.name != "up" && t.name != "down") dir = t.name;
    const Eigen::Vector2d out = dir == "left"    ? Eigen::Vector2d(0, *d)
                                : dir == "right" ? Eigen::Vector2d(0, -*d)
                                                 : Eigen::Vector2d(*d, 0);
    shape({out, Eigen::Vector2d::Zero()}, false, repeat);
    return true;
  }
  if (kind == "circle") {
    std::optional<double> r;
    for (std::size_t i = 0; i + 1 < c.size(); ++i) {
      if (c[i].is("", "radius")) r = amount(c, "m", i);
      if (c[i].is("", "diameter") && amount(c, "m", i)) r = *amount(c, "m", i) / 2.0;
    }
    if (!r && amount(c, "m")) r = *amount(c, "m") / 2.0;  // "a 2 m circle": its diameter
    if (!r) {
      problem = "How big a circle? Say for example \"fly a circle with a radius of 1 meter\".";
      return false;
    }
    // Twelve points, starting here, the centre to the left (or right).
    std::vector<Eigen::Vector2d> pts;
    for (int k = 1; k <= 12; ++k) {
      const double a = -std::numbers::pi / 2 + k * std::numbers::pi / 6;
      pts.emplace_back(*r * std::cos(a), *r + *r * std::sin(a));
    }
    pts.back() = Eigen::Vector2d::Zero();
    shape(pts, right, repeat);
    return true;
  }
  // Polygons: the sides from "N by M", "N m", "with N m sides".
  std::vector<double> sides;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c[i].kind.empty() && numberOf(c[i].name)) sides.push_back(*numberOf(c[i].name));
  if (sides.empty()) {
    problem = "How big? Say for example \"fly a " +
              std::string(kind == "rectangle" ? "3 by 2 meter" : "2 meter") + " " + kind + "\".";
    return false;
  }
  const double a = sides[0], b = kind == "rectangle" && sides.size() > 1 ? sides[1] : sides[0];
  if (kind == "triangle") {
    shape({{a, 0.0}, {a / 2, a * std::sqrt(3.0) / 2}, {0.0, 0.0}}, right, repeat);
  } else {
    shape({{a, 0.0}, {a, b}, {0.0, b}, {0.0, 0.0}}, right, repeat);
  }
  return true;
}

bool Builder::answerQuestion(const Tokens& c) {
  const std::string kind = c.front().name;
  const VehicleSnapshot& s = start;
  auto nearest = [&]() -> std::string {
    const Landmark* best = nullptr;
    double d_best = 2.0;
    for (const auto& l : world.landmarks) {
      const double d = (l.position_m.head<2>() - s.position_m.head<2>()).norm();
      if (d < d_best) {
        d_best = d;
        best = &l;
      }
    }
    return best ? ", near " + placeName(best->name) : "";
  };
  const std::string where = std::string(s.flying ? "flying at " : "on the ground at ") +
                            pointText(s.position_m) + nearest() + ", facing along " +
                            headingText(s.yaw_rad) + ", " +
                            fmtNum(round2((s.position_m.head<2>() - s.home_m.head<2>()).norm())) +
                            " m from where I took off";
  const std::string battery = s.battery_pct >= 0.0
                                  ? "My battery is at " + fmtNum(std::round(s.battery_pct)) + " %"
                                  : "I cannot read my battery level";
  is_question = true;
  if (kind == "where")
    answer = "I am " + where + ".";
  else if (kind == "battery")
    answer = battery + ".";
  else
    answer = "I am " + where + ". " + battery + ".";
  return true;
}

bool Builder::clause(Tokens c, int& repeat) {
  const Lexicon& lx = lexicon();
  std::vector<std::string> m;
  // Speed words anywhere: "slowly", "at 0.8 m/s".
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i].kind == "$") {
      speed = lx.speed(c[i].name);
      c.erase(c.begin() + static_cast<long>(i--));
    } else if (i + 2 < c.size() && c[i].is("", "at") && numberOf(c[i + 1].name) &&
               c[i + 2].is("", "m/s")) {
      speed = *numberOf(c[i + 1].name);
      c.erase(c.begin() + static_cast<long>(i), c.begin() + static_cast<long>(i) + 3);
      --i;
    }
  }
  // "drop down", "rise up": the direction says the verb again.
  for (std::size_t i = 0; i + 1 < c.size(); ++i)
    if ((c[i].is("@", "descend") && c[i + 1].is("%", "down")) ||
        (c[i].is("@", "ascend") && c[i + 1].is("%", "up")))
      c.erase(c.begin() + static_cast<long>(i + 1));
  // "right here", "right now": emphasis, not a direction.
  for (std::size_t i = 0; i + 1 < c.size(); ++i)
    if (c[i].is("%", "right") && c[i + 1].kind.empty() &&
        (c[i + 1].name == "here" || c[i + 1].name == "there" || c[i + 1].name == "now"))
      c.erase(c.begin() + static_cast<long>(i));
  // Repetition: "... 3 times", "... 3 more times".
  bool once = false;  // "... once": one time said (a spin once is a whole turn)
  if (c.size() >= 3 && c.back().is("", "times") && numberOf(c[c.size() - 2].name)) {
    repeat = static_cast<int>(*numberOf(c[c.size() - 2].name));
    once = repeat == 1;
    c.resize(c.size() - 2);
  }
  if (c.empty()) return true;
  auto is = [&](const char* p) { return Pattern(p).match(c, m); };
  auto num = [&](std::size_t i) { return std::stod(m.at(i)); };

  if (c.front().kind == "?" &&
      (c.front().name == "where" || c.front().name == "battery" || c.front().name == "status"))
    return answerQuestion(c);
  if (is("@stop")) return stop = true;
  if (is("@help")) return help = true;

  // Take-off and landing.
  if (is("@takeoff") || is("@takeoff to|at|up|and N m") || is("@takeoff up to N m") ||
      is("@takeoff and @ascend to N m") || is("@takeoff [and] @hover at N m")) {
    json s = {{"skill", "takeoff"}};
    if (!m.empty()) s["altitude_m"] = num(0);
    add(s);
    return true;
  }
  if (is("@land [here|now|there|immediately|where]") || is("@descend") ||
      is("@descend [and] @land") || is("@land on the ground") || is("@go @land")) {
    add({{"skill", "land"}});
    return true;
  }
  // "bring it down to half a meter": down to a height, not to the ground.
  if (is("@land to N m")) {
    climbTo(num(0));
    return true;
  }
  if (is("@land at|on|by|near|beside|next|in +")) {
    if (!gotoPhrase(m.back())) return false;
    add({{"skill", "land"}});
    return true;
  }
  // Altitude: "climb to 2 m" (a take-off when landed).
  if (is("@ascend|@descend|@go to N m [up]") || is("@go|@hover at N m") || is("@hover N m %up") ||
      is("@go|@ascend|@descend @ascend|@descend to N m") || is("@go %up|%down to N m")) {
    climbTo(num(0));
    return true;
  }
  // "to a height of 2 m", "set altitude to 2 m", "take off to an altitude of 1.5 m":
  // a word for height, a number, and nothing but verbs around them.
  if (has(c, "=", "altitude")) {
    static const std::set<std::string> glue = {
        "a",      "an",     "of",   "to",       "at",   "your", "the", "my", "set",
        "change", "adjust", "keep", "maintain", "hold", "m",    "new", "go"};
    bool only = true, takeoff = false;
    for (const auto& t : c) {
      if (t.kind == "=" || (t.kind.empty() && (numberOf(t.name) || glue.count(t.name)))) continue;
      if (t.kind == "@" && (t.name == "go" || t.name == "ascend" || t.name == "descend" ||
                            t.name == "hover" || t.name == "takeoff")) {
        takeoff |= t.name == "takeoff";
        continue;
      }
      only = false;
    }
    if (const auto z = amount(c, "m"); z && only) {
      if (takeoff)
        add({{"skill", "takeoff"}, {"altitude_m", *z}});
      else
        climbTo(*z);
      return true;
    }
  }
  // Home and back.
  if (is("@home [and] [@land]") || is("@back_verb [home|here] [and] [@land]") || is("@go @home") ||
      is("@back_verb to home|base")) {
    add({{"skill", "return_home"}});
    return true;
  }
  if (is("@back_verb|@go [to] @origin") || is("@back_verb|@go [back] to @origin") ||
      is("%back [again]") || is("@go %back [again]")) {
    json s = {{"skill", "goto"}};
    s.update(origin());
    add(s);
    return true;
  }
  if (is("@back_verb|@go [to] @launch_point") || is("@back_verb|@go [back] to @launch_point")) {
    json s = {{"skill", "goto"}};
    s.update(launchPoint());
    add(s);
    return true;
  }
  // Relative moves.
  if (is("[@go] % [by|for] N m") || is("[@go] N m [to] %")) {
    const bool dist_first = numberOf(m[0]).has_value();
    move(dist_first ? m[1] : m[0], num(dist_first ? 0 : 1));
    return true;
  }
  if (is("@back_verb [by|for] N m")) {
    move("back", num(0));
    return true;
  }
  if (is("@ascend [by|for] N m") || is("@go @ascend [by] N m")) {
    move("up", num(0));
    return true;
  }
  if (is("@descend [by|for] N m") || is("@go @descend [by] N m")) {
    move("down", num(0));
    return true;
  }
  if (is("@go N m")) {
    problem = "Which way should I go " + m[0] +
              " m? Say forward, back, left, right, up or down, or name a place.";
    return false;
  }
  if (is("@go %") || is("@ascend") || is("@go [a] [little] [bit] %")) {
    const std::string dir = m.empty() ? "up" : m.back();
    // "go up" on the ground: a take-off.
    if (dir == "up" && !v.flying) {
      add({{"skill", "takeoff"}});
      return true;
    }
    problem = "How far should I go " + dir + "? Say for example \"go " + dir + " 2 meters\".";
    return false;
  }
  // Turns and headings.
  if (is("@turn %left|%right [by] [N] [deg]") || is("@turn to the %left|%right [by] [N] [deg]") ||
      is("face|look %left|%right") || is("@turn [by] N deg [to] [the] [%left|%right]") ||
      is("@turn [by] N deg clockwise|counterclockwise|anticlockwise|counter-clockwise")) {
    // Captures: a direction name and/or a number, in either order.
    double d = 90.0;
    bool right = false;  // to the left unless "right" or "clockwise" is said
    for (const auto& x : m)
      if (numberOf(x)) d = *numberOf(x);
    if (has(c, "%", "right") || hasWord(c, "clockwise")) right = true;
    add({{"skill", "turn"}, {"yaw_deg", right ? -d : d}});
    return true;
  }
  // One whole turn: "spin around once", "turn all the way around", "do a full
  // rotation". Turning in place over 360 degrees is what a scan flies. ("Spin
  // around" alone is half a turn, as people spin round to face the other way;
  // "a full circle" is a shape: how big is asked.)
  const bool spin = std::any_of(c.begin(), c.end(), [](const Token& t) {
    return t.is("@", "turn") && t.said.rfind("spin", 0) == 0;
  });
  if ((spin && once && (is("@turn") || is("@turn around|round"))) ||
      is("@turn all the way around|round") || is("@turn [a] full|complete @turn|rotation") ||
      is("do|make [a|1] full|complete @turn|rotation") || (once && is("@turn completely|fully"))) {
    add({{"skill", "scan"}, {"sweep_deg", 360.0}});
    return true;
  }
  if (is("@turn around|round") || is("@turn %back") || is("@turn around|%back N deg") ||
      is("do a u-turn|uturn") || is("about face|about-face") || is("@turn the other way") ||
      is("face|look %back")) {
    add({{"skill", "turn"}, {"yaw_deg", 180.0}});
    return true;
  }
  if (is("@turn|face|point|look|@go [to] [towards|toward|to] [the] W") ||
      is("@turn to face [the] W") || is("@turn to heading N [deg]") || is("face heading N [deg]")) {
    const std::string h = m.back();
    const auto deg = numberOf(h)              ? numberOf(h)
                     : lx.headings().count(h) ? std::optional<double>(lx.headings().at(h))
                                              : std::nullopt;
    if (deg) {  // else not a heading: read on (it may be a place)
      add({{"skill", "turn"}, {"heading_deg", *deg}});
      return true;
    }
  }
  // "face the end of the corridor", "look toward the door": the heading to a place.
  if (is("@turn|face|look|point [to|towards|toward|at] [face] +")) {
    std::string said;
    if (const Landmark* l = place(m.back(), &said)) {
      ensureFlying();
      const Eigen::Vector2d d = l->position_m.head<2>() - v.position_m.head<2>();
      if (d.norm() > 0.3) {
        add({{"skill", "turn"}, {"heading_deg", std::round(std::atan2(d.y(), d.x()) / kDeg)}});
        return true;
      }
    }
  }
  // Hovering and waiting: "hover", "wait here for a minute", "after 5 seconds".
  if (is("@hover [here|there] [in] [place] [for] [N] [s|min]") ||
      is("@hover where [for] [N] [s|min]") || is("@hover [for] [a] while|bit|moment") ||
      is("[for] N s|min") || is("@hover [there|here] [for] N s|min")) {
    json s = {{"skill", "hover"}};
    for (std::size_t i = 0; i < m.size(); ++i)
      if (numberOf(m[i])) s["duration_s"] = num(i);
    add(s);
    return true;
  }
  // Scans.
  if (is("@scan [around] [the] [corridor|area|room|surroundings|everything]") ||
      is("do a N deg @scan") || is("@scan N deg") || is("@scan [around] N deg") ||
      is("do a N [deg] [@turn|@scan]") ||
      is("do|make|perform|run [a|an] [full|complete|short|little|new] @scan") ||
      is("@turn around and look")) {
    json s = {{"skill", "scan"}};
    if (!m.empty()) s["sweep_deg"] = num(0);
    add(s);
    return true;
  }
  // Shapes and patrols.
  for (const auto& t : c)
    if (t.kind == "#") return shapeClause(c, t.name, std::exchange(repeat, 1));
  // Counting, detecting, and who is at a place.
  if (c.front().kind == "?" && (c.front().name == "how_many" || c.front().name == "anyone" ||
                                c.front().name == "check_at" || c.front().name == "what_see")) {
    const std::string kind = c.front().name;
    std::size_t from = 1;
    // "how many people", "count the people": what is counted is people.
    if (kind == "how_many") {
      from = 0;
      for (std::size_t i = 1; i < c.size() && i < 4 && !from; ++i)
        if (c[i].is("@", "people")) from = i + 1;
      if (!from) {
        problem = "I can only count people. Say for example \"how many people can you see\".";
        return false;
      }
    }
    // Past tense: what was seen, without a new scan.
    static const std::set<std::string> past = {"saw",     "seen",    "did",   "were",
                                               "counted", "spotted", "found", "noticed",
                                               "met",     "passed",  "had"};
    static const std::set<std::string> at = {"at",     "near",   "by",    "in",
                                             "behind", "around", "close", "next",
                                             "beside", "inside", "on",    "over"};
    // "in the corridor", "in front of you": everywhere, not one place.
    static const std::set<std::string> here = {"here", "there", "view",    "sight",  "around",
                                               "me",   "area",  "now",     "nearby", "right",
                                               "you",  "us",    "corridor"};
    bool was_past = false;
    std::size_t loc = c.size();
    for (std::size_t i = from; i < c.size(); ++i) {
      if (c[i].kind.empty() && past.count(c[i].name)) was_past = true;
      const bool in_view = c[i].name == "in" && i + 1 < c.size() &&
                           (c[i + 1].name == "view" || c[i + 1].name == "sight");
      if (loc == c.size() && c[i].kind.empty() && at.count(c[i].name) && !in_view) loc = i;
    }
    // The place: the words from the preposition on, unless they only say "here".
    const Landmark* l = nullptr;
    std::string where_said;
    if (loc < c.size()) {
      std::vector<std::string> content;
      for (std::size_t i = loc; i < c.size(); ++i)
        if (!c[i].kind.empty() || past.count(c[i].name))
          break;
        else
          where_said += (where_said.empty() ? "" : " ") + c[i].said;
      for (const auto& w : lexicon().placeWords(wordsOf(where_said)))
        if (!here.count(w) && !at.count(w)) content.push_back(w);
      if (!content.empty()) {
        std::string said;
        l = place(where_said, &said);
        if (!l) return unknownPlace(where_said);
      }
    }
    const std::string where_text = l ? " " + where_said : "";
    if (kind == "check_at" && l) {
      // "check if there are people at the end of the corridor": go and look.
      add({{"skill", "goto"}, {"landmark", l->name}});
      countAndReport(where_text, nullptr, true);
      return true;
    }
    if (kind == "what_see") {
      if (!was_past) scanFirst();
      const std::string name = counter++ == 0 ? "seen" : "seen" + std::to_string(counter);
      json d = {{"skill", "detect"}, {"class", "person"}, {"as", name}};
      if (l) d["near"] = l->name;
      add(d);
      add({{"skill", "report"},
           {"text",
            "People seen" + where_text + ": {" + name + "}, at {" + name + ".positions}."}});
      return true;
    }
    if (kind == "anyone" && !l) {  // "is anyone there"
      scanFirst();
      add({{"skill", "detect"}, {"class", "person"}, {"as", "seen"}});
      add({{"skill", "report"}, {"text", "People seen: {seen}, at {seen.positions}."}});
      return true;
    }
    countAndReport(l ? where_text : std::string(" seen"), l, !was_past);
    return true;
  }
  // Going to places: "fly to the end of the corridor", "go back to the start".
  if (is("@go|@back_verb [to|towards|toward|into|onto] +")) {
    return gotoPhrase(m.back());
  }
  // "go down the hall to the wall", "fly up the corridor": along, not a height.
  if (is("@descend|@ascend the|this|that +")) return gotoPhrase(m.back());
  // No verb but a place, after a motion: "then the end of the corridor".
  problem = "I didn't understand \"" + clause_said + "\".";
  return false;
}

const char* kHelp =
    "I can take off, land, fly to a place (%s) or to coordinates, move forward, back, left, "
    "right, up or down by a distance, turn, hover, scan around, count or look for people, fly "
    "squares, rectangles, triangles and circles, go back and forth or patrol between two places, "
    "go back to where I started, come back home, and tell you where I am and how my battery is. "
    "For example: \"fly to %s\", \"go forward 3 meters then turn left\", \"how many people can "
    "you see\", \"come back and land\".";

std::string helpText(const Builder& b) {
  std::string places = b.knownPlaces();
  std::string example =
      b.world.landmarks.empty() ? "3, 1" : placeName(b.world.landmarks.back().name);
  char buf[1200];
  std::snprintf(buf, sizeof buf, kHelp, places.c_str(), example.c_str());
  return buf;
}

std::string lowerFirst(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

std::string upperFirst(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

/// A request's parts in the order they are to be done. Connectives that say
/// the order: "X after Y" and "after Y, X" do Y first; "before Y, X" does X
/// first; "X, but first Y" does Y first; every other joiner keeps the order.
struct Part {
  Tokens tokens;
  std::string said;  ///< its words as said, fillers too
  std::string mark;  ///< the connective before it: "", "sequence", "after", "before", "first"
  bool comma_after = false;
};

std::vector<std::pair<Tokens, std::string>> ordered(const Tokens& all) {
  std::vector<Part> parts(1);
  for (const Token& t : all) {
    if (t.kind == "^" || t.is("", ",")) {
      if (parts.back().tokens.empty()) {
        // "and then after taking off": the strongest mark stays.
        if (t.kind == "^" && (parts.back().mark.empty() || parts.back().mark == "sequence"))
          parts.back().mark = t.name;
        continue;
      }
      if (t.is("", ",")) parts.back().comma_after = true;
      parts.push_back({{}, "", t.kind == "^" ? t.name : "", false});
      continue;
    }
    // A stop word is a request of its own wherever it is ("... corridor abort").
    if (t.is("@", "stop") && !parts.back().tokens.empty()) parts.push_back({{}, "", "", false});
    parts.back().said += (parts.back().said.empty() ? "" : " ") + t.said;
    if (t.kind == "~") continue;
    parts.back().tokens.push_back(t);
    if (t.is("@", "stop")) parts.push_back({{}, "", "", false});
  }
  if (parts.back().tokens.empty()) parts.pop_back();
  static const std::regex ampersand(" & ");
  for (Part& p : parts) p.said = std::regex_replace(p.said, ampersand, " and ");
  // "when you're done, bring it home", "once that's finished land": what comes
  // after the rest, in the order said, not before the clause it follows.
  // ("through" and "over" are left out: "once you're through the door, land".)
  static const std::set<std::string> done = {"done", "finished", "finish", "complete", "completed"};
  static const std::set<std::string> done_glue = {
      "that", "that's", "thats",      "this",  "it",   "is",  "all",   "have", "has", "are",
      "been", "with",   "everything", "we're", "were", "i'm", "there", "here", "up"};
  for (Part& p : parts) {
    if (p.mark != "after") continue;
    std::size_t k = 0;
    bool said_done = false;
    while (k < p.tokens.size() && p.tokens[k].kind.empty() &&
           (done.count(p.tokens[k].name) || done_glue.count(p.tokens[k].name)))
      said_done |= done.count(p.tokens[k++].name) > 0;
    if (!said_done) continue;
    p.tokens.erase(p.tokens.begin(), p.tokens.begin() + static_cast<long>(k));
    p.mark = "sequence";
  }
  parts.erase(
      std::remove_if(parts.begin(), parts.end(), [](const Part& p) { return p.tokens.empty(); }),
      parts.end());
  // "when you get there", "once you arrive": nothing to do.
  static const Pattern arrive("[@go|arrive|reach|are|at] [there|it|that|arrive]");
  std::vector<std::string> caps;
  parts.erase(std::remove_if(
                  parts.begin(), parts.end(),
                  [&](const Part& p) { return p.mark == "after" && arrive.match(p.tokens, caps); }),
              parts.end());
  std::vector<std::pair<Tokens, std::string>> out;
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& p = parts[i];
    const bool leads = i == 0 || p.comma_after;  // "after Y, X" / "before Y, X"
    if (p.mark == "after" && !leads && !order.empty()) {
      order.insert(order.end() - 1, i);
    } else if (p.mark == "first" && i > 0) {
      order.insert(order.begin(), i);
    } else if (p.mark == "before" && leads && i + 1 < parts.size()) {
      order.push_back(i + 1);
      order.push_back(i);
      ++i;
    } else {
      order.push_back(i);
    }
  }
  for (std::size_t k : order) out.emplace_back(parts[k].tokens, parts[k].said);
  return out;
}

}  // namespace

std::string normalizeRequest(std::string_view text) {
  std::string s(text.substr(0, 2000));
  std::string t;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const unsigned char ch = static_cast<unsigned char>(s[i]);
    if (ch == 0xC2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) == 0xB0) {  // °
      t += " deg ";
      ++i;
    } else if (std::isalnum(ch) || ch == '.' || ch == '-' || ch == '/' || ch == '\'') {
      t += static_cast<char>(std::tolower(ch));
    } else if (ch == ',' || ch == ';' || ch == '!' || ch == '?' || ch == ':') {
      t += " , ";
    } else {
      t += ' ';
    }
  }
  // Compiled once: a regex is dear to build, and the voice path interprets
  // every close alternative of what it heard.
  static const std::regex sentence_end(R"(\.(?!\d))");
  static const std::regex unit_suffix(R"((\d)(m|cm|mm|ft|s|deg|m/s|min|in|yd)\b)");
  static const std::regex point_pair(R"(\b([xy]) (-?\d+(?:\.\d+)?) , ([yz]) (-?\d+(?:\.\d+)?)\b)");
  static const std::regex triple(R"((-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?)\b)");
  static const std::regex pair_after(
      R"((to|at|point|coordinates?|position) (-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?)\b)");
  // Sentence ends: a dot not between digits.
  t = replaceAll(t, sentence_end, " , ");
  t = replaceAll(t, unit_suffix, "$1 $2");
  std::vector<std::string> words = normalizeUnits(numbersToDigits(split(t)));
  // "your current altitude", "the present position": the only one there is.
  // "put her down", "take her up": the vehicle, as "it".
  static const std::set<std::string> handles = {"put", "set", "bring", "take", "get", "land"};
  static const std::set<std::string> movers = {"get",   "move",  "fly",  "go",
                                               "shift", "nudge", "steer"};
  static const std::set<std::string> ways = {"up",     "down",  "forward", "forwards",
                                             "ahead",  "back",  "left",    "right",
                                             "higher", "lower", "upwards", "backwards"};
  for (std::size_t i = 1; i < words.size(); ++i) {
    const std::string& prev = words[i - 1];
    if ((words[i] == "her" || words[i] == "him") && handles.count(prev)) words[i] = "it";
    // "get it up to 2 m", "move it forward": the vehicle is what moves anyway.
    if (words[i] == "it" && movers.count(prev) && i + 1 < words.size() && ways.count(words[i + 1]))
      words.erase(words.begin() + static_cast<long>(i--));
    // "come back to land", "return to land": to land is what the return is
    // for, as "come back and land".
    if (words[i] == "to" && i + 1 < words.size() && words[i + 1] == "land" &&
        (prev == "back" || prev == "return" || prev == "home"))
      words[i] = "and";
    if ((words[i] == "current" || words[i] == "present") &&
        (prev == "your" || prev == "the" || prev == "my" || prev == "its"))
      words.erase(words.begin() + static_cast<long>(i--));
  }
  t = join(words);
  // "x=3, y=1": one point, not two clauses.
  t = replaceAll(t, point_pair, "$1 $2 $3 $4");
  t = replaceAll(t, point_pair, "$1 $2 $3 $4");
  // Coordinates "3 , 1 , 1.5" (commas became separators above) and "( 3 , 1 )".
  t = replaceAll(t, triple, "xyz $1 $2 $3");
  t = replaceAll(t, pair_after, "$1 xyz $2 $3");
  return join(split(t));
}

Interpretation interpret(std::string_view text, const WorldInfo& world,
                         const VehicleSnapshot& vehicle, const ScriptLimits& limits) {
  Interpretation out;
  Builder b(world, vehicle);
  Tokens all = lexicon().tokens(split(normalizeRequest(text)));
  // "between A and B": that "and" joins two places, not two requests.
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].is("", "between"))
      for (std::size_t k = i + 1; k < all.size(); ++k)
        if (all[k].kind == "^" && all[k].said == "and") {
          all[k] = {"", "&", "&"};
          break;
        }
  // "yes", "no thanks": an answer, for the caller that asked.
  {
    Tokens words;
    for (const auto& t : all)
      if (t.kind != "~" && !t.is("", ",")) words.push_back(t);
    if (words.size() == 1 && words[0].kind == "!") {
      out.understood = true;
      out.answer = words[0].name;
      out.reply = out.answer == "yes" ? "Yes." : "No.";
      return out;
    }
  }
  auto clauses = ordered(all);
  // "go a bit higher, 50 cm": a distance alone completes the motion before it.
  static const Pattern distance("N m");
  std::vector<std::string> caps;
  for (std::size_t i = 1; i < clauses.size(); ++i)
    if (distance.match(clauses[i].first, caps)) {
      auto& prev = clauses[i - 1];
      prev.first.insert(prev.first.end(), clauses[i].first.begin(), clauses[i].first.end());
      prev.second += ", " + clauses[i].second;
      clauses.erase(clauses.begin() + static_cast<long>(i--));
    }
  if (clauses.empty()) {
    out.reply = "Say what the drone should do. " + helpText(b);
    return out;
  }
  // A stop anywhere is a stop, whatever the rest says or whether it can be read.
  const bool stop_said = std::any_of(clauses.begin(), clauses.end(), [](const auto& c) {
    return c.first.size() == 1 && c.first[0].is("@", "stop");
  });
  if (stop_said) {
    out.understood = true;
    out.stop = true;
    out.reply = clauses.size() == 1 ? "Stopping: braking and hovering."
                                    : "Stopping: braking and hovering. I did not do the rest of "
                                      "what you said; say it again when you want it.";
    return out;
  }
  for (const auto& [c, said] : clauses) {
    const std::size_t first_step = b.steps.size();
    int repeat = 1;
    b.speed = 0.0;
    b.clause_said = said;
    if (!b.clause(c, repeat)) {
      out.reply = b.problem + " " + helpText(b);
      return out;
    }
    if (repeat > 1 && b.steps.size() > first_step) {
      json body = json::array();
      for (std::size_t i = first_step; i < b.steps.size(); ++i) body.push_back(b.steps[i]);
      b.steps.erase(b.steps.begin() + static_cast<long>(first_step), b.steps.end());
      // The dry run saw the body once; the later steps see it repeated.
      for (int r = 1; r < repeat; ++r)
        for (const auto& s : body) {
          Step st{s["skill"].get<std::string>(), s, ""};
          st.args.erase("skill");
          if (b.v.flying) expectedDuration(st, world, b.v);
        }
      b.steps.push_back({{"repeat", repeat}, {"steps", body}});
    }
  }
  if (b.stop) {  // (a stop clause was caught above; this is "stop" read inside a rule)
    out.understood = true;
    out.stop = true;
    out.reply = "Stopping: braking and hovering.";
    return out;
  }
  if (b.is_question && b.steps.empty()) {
    out.understood = true;
    out.question = true;
    out.reply = b.answer;
    return out;
  }
  if (b.help && b.steps.empty()) {
    out.understood = true;
    out.reply = helpText(b);
    return out;
  }
  out.left_out = b.left_out;
  std::string notes;
  for (const auto& n : b.notes)
    if (notes.find(n) == std::string::npos) notes += (notes.empty() ? "" : "; ") + n;
  if (b.steps.empty()) {
    out.understood = !notes.empty();
    out.reply = notes.empty() ? "I didn't find anything to do in that. " + helpText(b)
                              : upperFirst(notes) + ".";
    return out;
  }
  json script = {{"version", 1}, {"steps", b.steps}};
  const ValidationResult r = validateScript(script, world, vehicle, limits);
  if (!r.ok()) {
    out.understood = true;
    out.reply = "I understood the request, but I won't fly it: ";
    for (std::size_t i = 0; i < r.problems.size() && i < 3; ++i)
      out.reply += (i ? "; " : "") + r.problems[i].message;
    out.reply += ".";
    return out;
  }
  out.understood = true;
  out.script = script;
  std::string plan;
  for (std::size_t i = 0; i < r.steps.size() && i < 12; ++i) {
    const std::string s = stepStartText(r.steps[i], world);
    if (s.empty()) continue;
    plan += (plan.empty() ? "" : ", then ") + lowerFirst(s);
  }
  if (r.steps.size() > 12) plan += ", ...";
  out.reply = (notes.empty() ? "" : upperFirst(notes) + ". ") + upperFirst(plan) + ".";
  // The frame "forward" is taken in, said once per heading.
  std::string frames;
  double last = 1e9;
  for (double y : b.move_frames) {
    if (std::abs(std::remainder(y - last, 2 * std::numbers::pi)) < 1e-3) continue;
    frames += std::string(frames.empty() ? " Forward is along " : "; after the turn, along ") +
              headingText(y);
    last = y;
  }
  if (!frames.empty()) out.reply += frames + ".";
  return out;
}

}  // namespace sf::skills
