#include "skills/interpreter.hpp"

#include "skills/feedback.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>

namespace sf::skills {

using nlohmann::json;

namespace {

const std::map<std::string, int> kSmall = {
    {"zero", 0},     {"one", 1},      {"two", 2},        {"three", 3},     {"four", 4},
    {"five", 5},     {"six", 6},      {"seven", 7},      {"eight", 8},     {"nine", 9},
    {"ten", 10},     {"eleven", 11},  {"twelve", 12},    {"thirteen", 13}, {"fourteen", 14},
    {"fifteen", 15}, {"sixteen", 16}, {"seventeen", 17}, {"eighteen", 18}, {"nineteen", 19}};
const std::map<std::string, int> kTens = {{"twenty", 20}, {"thirty", 30}, {"forty", 40},
                                          {"fifty", 50},  {"sixty", 60},  {"seventy", 70},
                                          {"eighty", 80}, {"ninety", 90}};
const std::set<std::string> kUnitWords = {"m",       "meter",   "meters", "metre",   "metres",
                                          "second",  "seconds", "minute", "minutes", "degree",
                                          "degrees", "foot",    "feet",   "deg",     "s"};

std::string fmtNum(double v) {
  std::ostringstream o;
  o << std::round(v * 1000.0) / 1000.0;
  return o.str();
}

bool isNumberWord(const std::string& w) {
  return kSmall.count(w) || kTens.count(w) || w == "hundred";
}

/// Number words to digits, in a token list.
std::vector<std::string> numbersToDigits(const std::vector<std::string>& in) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < in.size();) {
    const std::string& w = in[i];
    if (w == "once" || w == "twice" || w == "thrice") {
      out.push_back(w == "once" ? "1" : w == "twice" ? "2" : "3");
      out.push_back("times");
      ++i;
      continue;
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
      out.push_back("0.5");
      i += 2;
      continue;
    }
    if ((w == "a" || w == "an") && i + 1 < in.size() && kUnitWords.count(in[i + 1]) &&
        in[i + 1] != "s" && in[i + 1] != "m") {
      out.push_back("1");
      ++i;
      continue;
    }
    static const std::regex number(R"(-?\d+(\.\d+)?)");
    const bool digits = !w.empty() && std::regex_match(w, number);
    if (!digits && !isNumberWord(w)) {
      out.push_back(w);
      ++i;
      continue;
    }
    double value = 0.0;
    if (digits) {
      value = std::stod(w);
      ++i;
    } else {
      int total = 0;
      while (i < in.size() && isNumberWord(in[i])) {
        if (kTens.count(in[i]))
          total += kTens.at(in[i]);
        else if (kSmall.count(in[i]))
          total += kSmall.at(in[i]);
        else
          total = std::max(1, total) * 100;
        ++i;
      }
      value = total;
      if (i + 1 < in.size() && in[i] == "point" && (kSmall.count(in[i + 1]))) {
        ++i;
        std::string dec;
        while (i < in.size() && kSmall.count(in[i]) && kSmall.at(in[i]) < 10)
          dec += std::to_string(kSmall.at(in[i++]));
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

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::string join(const std::vector<std::string>& w, std::size_t from = 0,
                 std::size_t to = std::string::npos) {
  std::string s;
  for (std::size_t i = from; i < std::min(to, w.size()); ++i) s += (s.empty() ? "" : " ") + w[i];
  return s;
}

std::string replaceAll(std::string s, const std::regex& re, const std::string& with) {
  return std::regex_replace(s, re, with);
}

struct Builder {
  const WorldInfo& world;
  VehicleSnapshot v;
  json steps = json::array();
  std::string problem;  ///< why a clause could not be read
  bool stop = false, help = false;
  int counter = 0;

  void add(json step) {
    Step st{step["skill"].get<std::string>(), step, ""};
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

  /// A named place from words ("the end of the corridor", "behind the wall").
  const Landmark* place(const std::string& phrase, std::string* said) {
    static const std::set<std::string> filler = {"the",    "a",   "an",    "of",    "to",   "at",
                                                 "please", "now", "point", "place", "area", "its"};
    auto words = [&](const std::string& s) {
      std::string t = s;
      for (char& c : t)
        if (c == '_' || c == '\'') c = ' ';
      std::set<std::string> ws;
      for (const auto& w : split(t))
        if (!filler.count(w)) ws.insert(w);
      return ws;
    };
    const auto want = words(phrase);
    *said = phrase;
    if (want.empty()) return nullptr;
    const Landmark* exact = nullptr;
    std::vector<const Landmark*> partial;
    for (const auto& l : world.landmarks) {
      const auto have = words(l.name);
      if (have == want)
        exact = &l;
      else if (std::includes(have.begin(), have.end(), want.begin(), want.end()) ||
               std::includes(want.begin(), want.end(), have.begin(), have.end()))
        partial.push_back(&l);
    }
    if (exact) return exact;
    if (partial.size() == 1) return partial.front();
    return nullptr;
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

  /// Coordinates ("xyz 3 1 1.5", "x 3 y 1", "3 1") → goto fields.
  bool coordinates(const std::string& phrase, json& step) {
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

  void gotoPhrase(std::string phrase, double speed) {
    json step = {{"skill", "goto"}};
    if (speed > 0) step["speed_mps"] = speed;
    if (coordinates(phrase, step)) return add(step);
    std::string said;
    if (const Landmark* l = place(phrase, &said)) {
      step["landmark"] = l->name;
      return add(step);
    }
    problem = "I don't know a place called \"" + said + "\" here. The places I know are " +
              knownPlaces() + ", or give coordinates like \"fly to 3, 1\".";
  }

  void countAndReport(const std::string& where_text) {
    const std::string name = counter++ == 0 ? "people" : "people" + std::to_string(counter);
    add({{"skill", "count"}, {"class", "person"}, {"as", name}});
    add({{"skill", "report"}, {"text", "People" + where_text + ": {" + name + "}."}});
  }

  bool clause(std::string c);
};

double speedOf(std::string& c) {
  std::smatch m;
  static const std::regex at(
      R"( at (-?[\d.]+) (?:m/s|mps|meters? per second|m per second|metres? per second))");
  if (std::regex_search(c, m, at)) {
    const double v = std::stod(m[1].str());
    c = m.prefix().str() + m.suffix().str();
    return v;
  }
  static const std::regex slow(R"( (slowly|carefully|gently)\b)");
  if (std::regex_search(c, m, slow)) {
    c = m.prefix().str() + m.suffix().str();
    return 0.5;
  }
  static const std::regex fast(R"( (quickly|fast|at full speed)\b)");
  if (std::regex_search(c, m, fast)) {
    c = m.prefix().str() + m.suffix().str();
    return 0.0;
  }
  return 0.0;
}

bool Builder::clause(std::string c) {
  std::smatch m;
  // Politeness and filler at the front.
  static const std::regex lead(
      R"(^(?:(?:please|can you|could you|would you|will you|i want you to|i'd like you to|i would like you to|now|then|first|next|also|finally|and|ok|okay|hey|drone|so|just|go ahead and)\s+)+)");
  c = std::regex_replace(c, lead, "");
  static const std::regex tail(R"(\s+(?:please|now|for me|right now|thanks|thank you)$)");
  c = std::regex_replace(c, tail, "");
  if (c.empty()) return true;

  // Repetition: "... 3 times".
  int repeat = 1;
  static const std::regex times(R"(^(.*?) (\d+) times$)");
  if (std::regex_match(c, m, times)) {
    repeat = std::stoi(m[2].str());
    c = m[1].str();
  }
  const std::size_t first_step = steps.size();
  const double speed = speedOf(c);

  static const std::regex stop_re(
      R"(^(stop|abort|cancel|halt|freeze|emergency stop|stop everything|cancel (the )?mission|e-?stop)$)");
  static const std::regex help_re(
      R"(^(help|what can you do|hi|hello|hey there|what do you understand)$)");
  static const std::regex takeoff(
      R"(^(?:take ?off|launch|lift ?off|start flying|get airborne|go airborne)(?: (?:to|at|and climb to|and hover at|up to) (-?[\d.]+) m)?$)");
  static const std::regex land(
      R"(^(?:land|land here|land now|touch down|set down|descend and land|come down and land|put down)$)");
  static const std::regex home(
      R"(^(?:return|come back|go back|fly back|head back|return home|go home|come home|fly home|return to (?:home|base|the take-?off point|where you started|launch)|come back home|return to launch|rtl)(?: and land)?$)");
  static const std::regex climb_to(
      R"(^(?:(?:climb|ascend|rise|go up|fly up|descend|go down|come down) to|change altitude to|fly at|hold an altitude of) (?:an altitude of |altitude )?(-?[\d.]+) m(?: altitude| high)?$)");
  static const std::regex move1(
      R"(^(?:go|move|fly|head|step|drift|slide)?\s*(forward|forwards|ahead|back|backward|backwards|left|right|up|down)(?: by)? (-?[\d.]+) m$)");
  static const std::regex move2(
      R"(^(?:go|move|fly|head|step|drift|slide)?\s*(-?[\d.]+) m (forward|forwards|ahead|back|backward|backwards|left|right|up|down|to the left|to the right)$)");
  static const std::regex updown(
      R"(^(climb|ascend|rise|descend|drop|sink|lower)(?: by)? (-?[\d.]+) m$)");
  static const std::regex move_nodist(
      R"(^(?:go|move|fly|head|step)\s+(forward|forwards|ahead|back|backward|backwards|left|right|up|down)$)");
  static const std::regex turn1(
      R"(^(?:turn|rotate|yaw|spin)(?: to the)? (left|right)(?: by)?(?: (-?[\d.]+) deg)?$)");
  static const std::regex turn2(
      R"(^(?:turn|rotate|yaw|spin)(?: by)? (-?[\d.]+) deg(?: to the| to)? ?(left|right|clockwise|counterclockwise|anticlockwise|counter-clockwise)?$)");
  static const std::regex turn_around(
      R"(^(?:turn around|turn back|do a u-?turn|spin around|about face)$)");
  static const std::regex heading(
      R"(^(?:turn to|face|point|look|head)(?: to| toward| towards)?(?: the)? (north|south|east|west|heading (-?[\d.]+)(?: deg)?)$)");
  static const std::regex hover(
      R"(^(?:hover|wait|hold|stay|pause|hold position|stay there|stay here|hover in place|wait there)(?: (?:there|here|in place))?(?: for)?(?: (-?[\d.]+) (s|min))?$)");
  static const std::regex scan(
      R"(^(?:scan|look around|survey|sweep|have a look around|look around you|scan the area|scan around|scan the room|do a scan|do a (-?[\d.]+) deg scan|scan (-?[\d.]+) deg)$)");
  static const std::regex how_many(
      R"(^(?:how many (?:people|persons|humans|pedestrians)(?: (?:can you see|do you see|are there|are around|are here|did you see|are in view))?|count (?:the |all )?(?:people|persons|pedestrians|humans)(?: you see| in view| around)?)$)");
  static const std::regex what_see(
      R"(^(?:what do you see|what can you see|detect people|look for people|find people|who is there|is anyone there|is there anyone|are there (?:any )?people(?: around| here)?|do you see (?:anyone|any people|people))$)");
  static const std::regex check_at(
      R"(^(?:check|see|look|find out|tell me)(?: if| whether)? (?:there (?:are|is) )?(?:any )?(?:people|anyone|someone|persons?|somebody|a person) (.+)$)");
  static const std::regex goto_re(
      R"(^(?:go|fly|head|move|navigate|proceed|travel|get|come)(?: over| back)? (?:to|towards|toward|into) (.+)$)");
  static const std::regex rect(
      R"(^(?:fly|do|make|trace|draw)?\s*(?:a |an )?(-?[\d.]+)(?: m)? (?:by|x) (-?[\d.]+)(?: m)? (?:rectangle|rectangular path|box)(?: to the (left|right))?$)");
  static const std::regex square(
      R"(^(?:fly|do|make|trace|draw)?\s*(?:a |an )?(?:(-?[\d.]+) m square|square (?:of|with sides of|with side) (-?[\d.]+) m)(?: to the (left|right))?$)");
  static const std::regex patrol(
      R"(^(?:patrol|fly back and forth|go back and forth|shuttle) between (.+) & (.+)$)");

  if (std::regex_match(c, stop_re)) {
    stop = true;
    return true;
  }
  if (std::regex_match(c, help_re)) {
    help = true;
    return true;
  }
  if (std::regex_match(c, m, takeoff)) {
    json s = {{"skill", "takeoff"}};
    if (m[1].matched) s["altitude_m"] = std::stod(m[1].str());
    add(s);
  } else if (std::regex_match(c, land)) {
    // "come back and land": return_home already lands.
    if (!steps.empty() && steps.back()["skill"] == "return_home") return true;
    add({{"skill", "land"}});
  } else if (std::regex_match(c, home)) {
    add({{"skill", "return_home"}});
  } else if (std::regex_match(c, m, climb_to)) {
    if (!steps.empty() && steps.back()["skill"] == "takeoff") {
      steps.back()["altitude_m"] = std::stod(m[1].str());
      v.position_m.z() = std::stod(m[1].str());
      return true;
    }
    add({{"skill", "goto"},
         {"x_m", v.position_m.x()},
         {"y_m", v.position_m.y()},
         {"z_m", std::stod(m[1].str())}});
  } else if (std::regex_match(c, m, move1) || std::regex_match(c, m, move2) ||
             std::regex_match(c, m, updown)) {
    std::string dir, dist;
    if (std::isdigit(static_cast<unsigned char>(m[1].str()[0])) || m[1].str()[0] == '-') {
      dist = m[1].str();
      dir = m[2].str();
    } else {
      dir = m[1].str();
      dist = m[2].str();
    }
    if (dir == "to the left") dir = "left";
    if (dir == "to the right") dir = "right";
    if (dir == "forwards" || dir == "ahead") dir = "forward";
    if (dir == "backward" || dir == "backwards") dir = "back";
    if (dir == "climb" || dir == "ascend" || dir == "rise") dir = "up";
    if (dir == "descend" || dir == "drop" || dir == "sink" || dir == "lower") dir = "down";
    json s = {{"skill", "move"}, {"direction", dir}, {"distance_m", std::stod(dist)}};
    if (speed > 0) s["speed_mps"] = speed;
    add(s);
  } else if (std::regex_match(c, m, move_nodist)) {
    problem = "How far should I go " + m[1].str() + "? Say for example \"go " + m[1].str() +
              " 2 meters\".";
    return false;
  } else if (std::regex_match(c, m, turn1)) {
    const double d = m[2].matched ? std::stod(m[2].str()) : 90.0;
    add({{"skill", "turn"}, {"yaw_deg", m[1].str() == "left" ? d : -d}});
  } else if (std::regex_match(c, m, turn2)) {
    const double d = std::stod(m[1].str());
    const std::string side = m[2].matched ? m[2].str() : "left";
    const bool right = side == "right" || side == "clockwise";
    add({{"skill", "turn"}, {"yaw_deg", right ? -d : d}});
  } else if (std::regex_match(c, turn_around)) {
    add({{"skill", "turn"}, {"yaw_deg", 180.0}});
  } else if (std::regex_match(c, m, heading)) {
    const std::string h = m[1].str();
    const double deg = h == "east"    ? 0
                       : h == "north" ? 90
                       : h == "west"  ? 180
                       : h == "south" ? -90
                                      : std::stod(m[2].str());
    add({{"skill", "turn"}, {"heading_deg", deg}});
  } else if (std::regex_match(c, m, hover)) {
    json s = {{"skill", "hover"}};
    if (m[1].matched) s["duration_s"] = std::stod(m[1].str()) * (m[2].str() == "min" ? 60.0 : 1.0);
    add(s);
  } else if (std::regex_match(c, m, scan)) {
    json s = {{"skill", "scan"}};
    if (m[1].matched) s["sweep_deg"] = std::stod(m[1].str());
    if (m[2].matched) s["sweep_deg"] = std::stod(m[2].str());
    add(s);
  } else if (std::regex_match(c, how_many)) {
    if (v.flying) add({{"skill", "scan"}});
    countAndReport(" seen");
  } else if (std::regex_match(c, what_see)) {
    if (v.flying) add({{"skill", "scan"}});
    const std::string name = counter++ == 0 ? "seen" : "seen" + std::to_string(counter);
    add({{"skill", "detect"}, {"class", "person"}, {"as", name}});
    add({{"skill", "report"},
         {"text", "People seen: {" + name + "}, at {" + name + ".positions}."}});
  } else if (std::regex_match(c, m, check_at)) {
    std::string where = m[1].str();
    std::string said;
    const Landmark* l = place(where, &said);
    if (!l) {
      problem = "I don't know a place called \"" + said + "\" here. The places I know are " +
                knownPlaces() + ".";
      return false;
    }
    if (!v.flying) add({{"skill", "takeoff"}});
    add({{"skill", "goto"}, {"landmark", l->name}});
    add({{"skill", "scan"}});
    countAndReport(" " + where);
  } else if (std::regex_match(c, m, patrol)) {
    json wps = json::array();
    for (int k = 1; k <= 2; ++k) {
      json step;
      std::string said;
      if (coordinates(m[k].str(), step)) {
        wps.push_back(step);
      } else if (const Landmark* l = place(m[k].str(), &said)) {
        wps.push_back({{"landmark", l->name}});
      } else {
        problem = "I don't know a place called \"" + said + "\" here. The places I know are " +
                  knownPlaces() + ".";
        return false;
      }
    }
    json s = {{"skill", "fly_path"}, {"waypoints", wps}, {"loop", std::max(1, repeat)}};
    if (speed > 0) s["speed_mps"] = speed;
    repeat = 1;
    add(s);
  } else if (std::regex_match(c, m, rect) || std::regex_match(c, m, square)) {
    double a = 0, b = 0;
    std::string side;
    if (m.size() == 4 && m[1].matched && m[2].matched && c.find("square") == std::string::npos) {
      a = std::stod(m[1].str());
      b = std::stod(m[2].str());
      side = m[3].str();
    } else {
      a = b = std::stod(m[1].matched ? m[1].str() : m[2].str());
      side = m[3].str();
    }
    const double sgn = side == "right" ? -1.0 : 1.0;
    const Eigen::Vector3d p0 = v.position_m;
    const Eigen::Vector3d fwd(std::cos(v.yaw_rad), std::sin(v.yaw_rad), 0.0);
    const Eigen::Vector3d left = sgn * Eigen::Vector3d(-fwd.y(), fwd.x(), 0.0);
    json wps = json::array();
    for (const Eigen::Vector3d& p :
         {Eigen::Vector3d(p0 + a * fwd), Eigen::Vector3d(p0 + a * fwd + b * left),
          Eigen::Vector3d(p0 + b * left), p0}) {
      wps.push_back({{"x_m", std::round(p.x() * 100) / 100},
                     {"y_m", std::round(p.y() * 100) / 100},
                     {"z_m", std::round(p.z() * 100) / 100}});
    }
    if (!v.flying) {
      problem = "I need to be flying to fly a rectangle; say \"take off and fly a " + fmtNum(a) +
                " by " + fmtNum(b) + " meter rectangle\".";
      return false;
    }
    json s = {{"skill", "fly_path"}, {"waypoints", wps}, {"loop", std::max(1, repeat)}};
    if (speed > 0) s["speed_mps"] = speed;
    repeat = 1;
    add(s);
  } else if (std::regex_match(c, m, goto_re)) {
    std::string target = m[1].str();
    static const std::regex home_words(
        R"(^(?:home|base|the take-?off point|where you started|launch)$)");
    if (std::regex_match(target, home_words) && !world.findLandmark("home")) {
      add({{"skill", "return_home"}});
    } else {
      gotoPhrase(target, speed);
      if (!problem.empty()) return false;
    }
  } else {
    problem = "I didn't understand \"" + c + "\".";
    return false;
  }
  if (repeat > 1) {
    json body = json::array();
    for (std::size_t i = first_step; i < steps.size(); ++i) body.push_back(steps[i]);
    steps.erase(steps.begin() + static_cast<long>(first_step), steps.end());
    // Re-add through the dry run, so later steps see the repeated motion.
    for (int r = 1; r < repeat; ++r)
      for (const auto& s : body) {
        Step st{s["skill"].get<std::string>(), s, ""};
        st.args.erase("skill");
        if (v.flying) expectedDuration(st, world, v);
      }
    steps.push_back({{"repeat", repeat}, {"steps", body}});
  }
  return true;
}

const char* kHelp =
    "I can take off, land, fly to a place (%s) or to coordinates, move forward, back, left, "
    "right, up or down by a distance, turn, hover, scan around, count or look for people, fly a "
    "rectangle, patrol between two places, and come back home. For example: \"take off and fly "
    "to %s\", \"go forward 3 meters then turn left\", \"how many people can you see\", \"come "
    "back and land\".";

std::string helpText(const Builder& b) {
  std::string places = b.knownPlaces();
  std::string example =
      b.world.landmarks.empty() ? "3, 1" : placeName(b.world.landmarks.back().name);
  char buf[1024];
  std::snprintf(buf, sizeof buf, kHelp, places.c_str(), example.c_str());
  return buf;
}

std::string lowerFirst(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(s[0])));
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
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
  // Sentence ends: a dot not between digits.
  t = replaceAll(t, std::regex(R"(\.(?!\d))"), " , ");
  t = replaceAll(t, std::regex(R"((\d)(m|cm|ft|s|deg|m/s)\b)"), "$1 $2");
  std::vector<std::string> words = numbersToDigits(split(t));
  t = join(words);
  // Coordinates "3 , 1 , 1.5" (commas became separators above) and "( 3 , 1 )".
  t = replaceAll(t, std::regex(R"((-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?)\b)"),
                 "xyz $1 $2 $3");
  t = replaceAll(
      t,
      std::regex(R"((to|at|point|coordinates?|position) (-?\d+(?:\.\d+)?) , (-?\d+(?:\.\d+)?)\b)"),
      "$1 xyz $2 $3");
  // Units.
  t = replaceAll(t, std::regex(R"(\b(meters|meter|metres|metre)\b)"), "m");
  t = replaceAll(t, std::regex(R"(\b(degrees|degree)\b)"), "deg");
  t = replaceAll(t, std::regex(R"(\b(seconds|second|secs|sec)\b)"), "s");
  t = replaceAll(t, std::regex(R"(\b(minutes|minute|mins)\b)"), "min");
  t = replaceAll(t, std::regex(R"(\bm per s\b|\bm/s\b)"), "m/s");
  t = replaceAll(t, std::regex(R"(\b(-?\d+(?:\.\d+)?) (?:cm|centimeters|centimetres)\b)"), "#CM$1");
  t = replaceAll(t, std::regex(R"(\b(-?\d+(?:\.\d+)?) (?:ft|feet|foot)\b)"), "#FT$1");
  // Unit conversions to metres.
  std::smatch m;
  static const std::regex cm(R"(#CM(-?[\d.]+))"), ft(R"(#FT(-?[\d.]+))");
  while (std::regex_search(t, m, cm))
    t = m.prefix().str() + fmtNum(std::stod(m[1].str()) / 100.0) + " m" + m.suffix().str();
  while (std::regex_search(t, m, ft))
    t = m.prefix().str() + fmtNum(std::stod(m[1].str()) * 0.3048) + " m" + m.suffix().str();
  t = replaceAll(t, std::regex(R"(\bthe drone\b|\bdrone\b)"), " ");
  return join(split(t));
}

Interpretation interpret(std::string_view text, const WorldInfo& world,
                         const VehicleSnapshot& vehicle, const ScriptLimits& limits) {
  Interpretation out;
  Builder b{world, vehicle, json::array(), {}, false, false, 0};
  std::string t = normalizeRequest(text);
  // Protect "between A and B" from the clause split.
  t = replaceAll(t, std::regex(R"(between (.+?) and )"), "between $1 & ");
  t = replaceAll(
      t, std::regex(R"(\b(and then|after that|afterwards|and finally|and after that)\b)"), " , ");
  t = replaceAll(t, std::regex(R"(\b(then|and)\b)"), " , ");
  std::vector<std::string> clauses;
  {
    std::string cur;
    for (const auto& w : split(t)) {
      if (w == ",") {
        if (!cur.empty()) clauses.push_back(cur);
        cur.clear();
      } else {
        cur += (cur.empty() ? "" : " ") + w;
      }
    }
    if (!cur.empty()) clauses.push_back(cur);
  }
  if (clauses.empty()) {
    out.reply = "Say what the drone should do. " + helpText(b);
    return out;
  }
  for (const auto& c : clauses) {
    if (!b.clause(c)) {
      out.reply = b.problem + " " + helpText(b);
      return out;
    }
  }
  if (b.stop && b.steps.empty()) {
    out.understood = true;
    out.stop = true;
    out.reply = "Stopping: braking and hovering.";
    return out;
  }
  if (b.help && b.steps.empty()) {
    out.understood = true;
    out.reply = helpText(b);
    return out;
  }
  if (b.steps.empty()) {
    out.reply = "I didn't find anything to do in that. " + helpText(b);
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
  if (!plan.empty()) plan[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(plan[0])));
  out.reply = plan + ".";
  return out;
}

}  // namespace sf::skills
