#include "skills/feedback.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <regex>

namespace sf::skills {

using nlohmann::json;

namespace {
constexpr double kPi = std::numbers::pi;

std::string f1(double v) {
  return fixed(v, 1);
}
std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", std::round(v * 10.0) / 10.0);
  return buf;
}
}  // namespace

std::string fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string placeName(const std::string& landmark) {
  std::string s = landmark;
  for (char& c : s)
    if (c == '_') c = ' ';
  // "behind the wall", not "the behind wall": a place named by a preposition
  // keeps it in front.
  for (const char* prep : {"behind ", "in front of ", "next to ", "near ", "under ", "above "})
    if (s.rfind(prep, 0) == 0) {
      const std::string rest = s.substr(std::string(prep).size());
      return prep + (rest.rfind("the ", 0) == 0 ? rest : "the " + rest);
    }
  return "the " + s;
}

std::string pointText(const Eigen::Vector3d& p) {
  return "(" + f1(p.x()) + ", " + f1(p.y()) + ", " + f1(p.z()) + ")";
}

std::string countText(std::size_t n, const std::string& cls) {
  const std::string plural = cls == "person" ? "people" : cls + "s";
  if (n == 0) return "no " + plural;
  return std::to_string(n) + " " + (n == 1 ? cls : plural);
}

std::string relativePlace(const Eigen::Vector2d& object, const autopilot::VehicleState& state) {
  const Eigen::Vector2d d = object - state.position_m.head<2>();
  const double bearing = std::remainder(std::atan2(d.y(), d.x()) - state.yaw_rad, 2 * kPi);
  const double deg = std::abs(bearing) * 180.0 / kPi;
  const std::string side = bearing > 0 ? "left" : "right";
  std::string where;
  if (deg < 25)
    where = "ahead";
  else if (deg < 70)
    where = "ahead on my " + side;
  else if (deg < 110)
    where = "to my " + side;
  else if (deg < 155)
    where = "behind me on my " + side;
  else
    where = "behind me";
  return f1(d.norm()) + " m " + where;
}

std::string motionText(const Eigen::Vector2d& object, const Eigen::Vector2d& velocity,
                       const autopilot::VehicleState& state) {
  const double speed = velocity.norm();
  if (speed < 0.3) return "standing still";
  const Eigen::Vector2d to_me = (state.position_m.head<2>() - object).normalized();
  const double c = velocity.normalized().dot(to_me);
  const std::string how = c > 0.7    ? "walking toward me"
                          : c < -0.7 ? "walking away from me"
                                     : "crossing my path";
  return how + " at " + f1(speed) + " m/s";
}

std::string stepStartText(const Step& st, const WorldInfo& /*world*/) {
  const json& a = st.args;
  const std::string& s = st.skill;
  if (s == "takeoff") return "Taking off to " + g(a["altitude_m"].get<double>()) + " m.";
  if (s == "land") return "Landing.";
  if (s == "goto") {
    if (a.contains("landmark"))
      return "Flying to " + placeName(a["landmark"].get<std::string>()) + ".";
    std::string t = "Flying to (" + f1(a["x_m"].get<double>()) + ", " + f1(a["y_m"].get<double>());
    if (a.contains("z_m")) t += ", " + f1(a["z_m"].get<double>());
    return t + ").";
  }
  if (s == "move")
    return "Moving " + a["direction"].get<std::string>() + " " + g(a["distance_m"].get<double>()) +
           " m.";
  if (s == "turn") {
    if (a.contains("heading_deg"))
      return "Turning to heading " + g(a["heading_deg"].get<double>()) + "°.";
    const double d = a["yaw_deg"].get<double>();
    return std::string("Turning ") + (d >= 0 ? "left " : "right ") + g(std::abs(d)) + "°.";
  }
  if (s == "hover") return "Hovering for " + g(a["duration_s"].get<double>()) + " s.";
  if (s == "scan") return "Scanning " + g(a["sweep_deg"].get<double>()) + "° around me.";
  if (s == "detect")
    return "Looking for " + countText(2, a["class"].get<std::string>()).substr(2) + ".";
  if (s == "count")
    return "Counting " + countText(2, a["class"].get<std::string>()).substr(2) + ".";
  if (s == "report") return "";
  if (s == "return_home") return "Returning home.";
  if (s == "fly_path") {
    const auto n = a["waypoints"].size();
    const long long loops = a["loop"].get<long long>();
    return "Following a path of " + std::to_string(n) + " waypoint" + (n == 1 ? "" : "s") +
           (loops > 1 ? ", " + std::to_string(loops) + " times." : ".");
  }
  return s + ".";
}

std::string stepDoneText(const Step& st, const WorldInfo& /*world*/,
                         const autopilot::VehicleState& state) {
  const json& a = st.args;
  const std::string& s = st.skill;
  if (s == "takeoff") return "Airborne at " + f1(state.position_m.z()) + " m.";
  if (s == "land") return "Landed.";
  if (s == "goto") {
    if (a.contains("landmark"))
      return "Arrived at " + placeName(a["landmark"].get<std::string>()) + ".";
    return "Arrived at " + pointText(state.position_m) + ".";
  }
  if (s == "move" || s == "fly_path") return "Done; now at " + pointText(state.position_m) + ".";
  if (s == "turn")
    return "Facing " + g(std::remainder(state.yaw_rad, 2 * kPi) * 180.0 / kPi) + "°.";
  if (s == "hover") return "";
  if (s == "scan") return "Scan complete.";
  if (s == "return_home") return "Home and landed.";
  return "";
}

std::string autopilotEventText(const autopilot::Event& e, const autopilot::VehicleState& state,
                               const std::vector<perception::Track>& tracks) {
  using autopilot::EventType;
  const perception::Track* track = nullptr;
  for (const auto& t : tracks)
    if (t.id == e.track_id) track = &t;
  switch (e.type) {
    case EventType::kPersonDetected: {
      const Eigen::Vector2d p = e.where.head<2>();
      const Eigen::Vector2d v = track ? track->kf.velocity() : Eigen::Vector2d::Zero();
      return "I see a person " + relativePlace(p, state) + ", " + motionText(p, v, state) + ".";
    }
    case EventType::kCollisionPredicted:
      if (track) return "A person is coming into my path; replanning around them.";
      return "My path is blocked; replanning.";
    case EventType::kReplanned:
      return "Found a new path around them.";
    case EventType::kNoSafeTrajectory:
      return "No safe way forward right now: braking and hovering at " + pointText(e.where) +
             ". I'll keep looking for a way.";
    case EventType::kResumed:
      return "The way is clear again; continuing.";
    case EventType::kEvading:
      return "A person is coming my way; moving out of their way to " + pointText(e.where) + ".";
    case EventType::kGoalMoved:
      return "Going to " + pointText(e.where) +
             " instead: the place asked for is too near a wall or an obstacle to fly to.";
    case EventType::kSpeedRaised:
      return "People are near: flying faster than the " + f1(e.speed_mps) + " m/s" +
             " asked for where I need to, to keep out of their way.";
    case EventType::kGoalSet:
    case EventType::kGoalReached:
      return "";
  }
  return "";
}

std::string fillReport(const std::string& text, const json& results) {
  static const std::regex ref(R"(\{([a-z_][a-z0-9_]*)(\.([a-z_]+))?\})");
  std::string out;
  auto last = text.cbegin();
  for (auto it = std::sregex_iterator(text.begin(), text.end(), ref); it != std::sregex_iterator();
       ++it) {
    out.append(last, (*it)[0].first);
    last = (*it)[0].second;
    const std::string name = (*it)[1].str(), field = (*it)[3].str();
    if (!results.contains(name)) {
      out += (*it)[0].str();
      continue;
    }
    const json& r = results[name];
    if (field.empty() || field == "count") {
      // `{people}` says how sure the count is; `{people.count}` is the number alone.
      const int n = r.value("count", 0), fewest = r.value("count_min", n),
                most = r.value("count_max", n);
      out += std::to_string(n);
      if (field.empty() && fewest < n) {
        out += " (perhaps " + std::to_string(fewest) + ")";
      } else if (field.empty() && most > n) {
        out += " (perhaps " + std::to_string(most) + ")";
      }
    } else if (field == "count_min" || field == "count_max") {
      out += std::to_string(r.value(field, r.value("count", 0)));
    } else if (field == "positions") {
      std::string list;
      const auto& objs = r.value("objects", json::array());
      for (std::size_t i = 0; i < objs.size(); ++i) {
        if (i) list += i + 1 == objs.size() ? " and " : ", ";
        list +=
            "(" + f1(objs[i]["x_m"].get<double>()) + ", " + f1(objs[i]["y_m"].get<double>()) + ")";
      }
      out += list.empty() ? "nowhere" : list;
    } else {
      out += (*it)[0].str();
    }
  }
  out.append(last, text.cend());
  return out;
}

}  // namespace sf::skills
