#include "skills/safety.hpp"

#include "skills/feedback.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace sf::skills {

using nlohmann::json;

const char* to_string(FailsafeAction a) {
  switch (a) {
    case FailsafeAction::kReport:
      return "report";
    case FailsafeAction::kHold:
      return "hold";
    case FailsafeAction::kReturnHome:
      return "return_home";
    case FailsafeAction::kLand:
      return "land";
  }
  return "?";
}

std::optional<FailsafeAction> failsafeActionFrom(std::string_view s) {
  for (auto a : {FailsafeAction::kReport, FailsafeAction::kHold, FailsafeAction::kReturnHome,
                 FailsafeAction::kLand})
    if (s == to_string(a)) return a;
  return std::nullopt;
}

const char* to_string(Failsafe f) {
  switch (f) {
    case Failsafe::kGeofence:
      return "geofence";
    case Failsafe::kAltitude:
      return "altitude";
    case Failsafe::kClearance:
      return "clearance";
    case Failsafe::kSensorDropout:
      return "sensor_dropout";
    case Failsafe::kPlanner:
      return "planner";
    case Failsafe::kBatteryLow:
      return "battery_low";
    case Failsafe::kBatteryCritical:
      return "battery_critical";
  }
  return "?";
}

namespace {

std::string f1(double v) {
  return fixed(v, 1);
}
std::string f0(double v) {
  return fixed(v, 0);
}

// One failsafe's keys: a threshold (named per failsafe) and an action.
struct Keys {
  const char* name;
  const char* threshold;
  double* value;
  double lo, hi;
  FailsafeAction* action;
};

std::vector<Keys> keysOf(SafetyParams& p) {
  return {
      {"geofence", "margin_m", &p.geofence_margin_m, 0.0, 5.0, &p.geofence_action},
      {"altitude", "max_m", &p.max_altitude_m, 0.0, 500.0, &p.altitude_action},
      {"clearance", "min_m", &p.min_person_clearance_m, 0.0, 10.0, &p.clearance_action},
      {"sensor_dropout", "timeout_s", &p.sensor_timeout_s, 0.05, 60.0, &p.sensor_action},
      {"planner", "timeout_s", &p.planner_timeout_s, 0.1, 600.0, &p.planner_action},
      {"battery_low", "percent", &p.battery_low_percent, 0.0, 100.0, &p.battery_low_action},
      {"battery_critical", "percent", &p.battery_critical_percent, 0.0, 100.0,
       &p.battery_critical_action},
  };
}

[[noreturn]] void bad(const std::string& key, const std::string& why) {
  throw std::invalid_argument("/" + key + " " + why);
}

double number(const json& v, const std::string& key, double lo, double hi) {
  if (!v.is_number()) bad(key, "must be a number");
  const double d = v.get<double>();
  if (!(d >= lo && d <= hi))
    bad(key, "must be in [" + f1(lo) + ", " + f1(hi) + "] (got " + v.dump() + ")");
  return d;
}

}  // namespace

void applySafetyJson(SafetyParams& p, const json& j) {
  if (!j.is_object()) bad("", "must be an object");
  auto keys = keysOf(p);
  for (const auto& [name, v] : j.items()) {
    if (name == "battery") {
      if (!v.is_object()) bad("battery", "must be an object");
      vehicle::BatteryParams& b = p.battery;
      for (const auto& [k, x] : v.items()) {
        const std::string key = "battery/" + k;
        if (k == "capacity_wh")
          b.capacity_wh = number(x, key, 0.1, 10000.0);
        else if (k == "initial_percent")
          b.initial_percent = number(x, key, 0.0, 100.0);
        else if (k == "hover_power_w")
          b.hover_power_w = number(x, key, 0.0, 100000.0);
        else if (k == "power_per_mps2_w")
          b.power_per_mps2_w = number(x, key, 0.0, 10000.0);
        else if (k == "charge_percent_per_min")
          b.charge_percent_per_min = number(x, key, 0.0, 1000.0);
        else
          bad(key, "is not a known setting (see docs/safety.md)");
      }
      continue;
    }
    const std::string failsafe = name;  // (a structured binding cannot be captured in C++20)
    auto it =
        std::find_if(keys.begin(), keys.end(), [&](const Keys& k) { return failsafe == k.name; });
    if (it == keys.end()) bad(name, "is not a known failsafe (see docs/safety.md)");
    if (!v.is_object()) bad(name, "must be an object");
    for (const auto& [k, x] : v.items()) {
      const std::string key = name + "/" + k;
      if (k == it->threshold) {
        *it->value = number(x, key, it->lo, it->hi);
      } else if (k == "action") {
        const auto a = x.is_string() ? failsafeActionFrom(x.get<std::string>()) : std::nullopt;
        if (!a) bad(key, "must be one of report, hold, return_home, land");
        *it->action = *a;
      } else {
        bad(key, std::string("is not a known setting (") + it->threshold + " or action)");
      }
    }
  }
  if (p.battery_critical_percent > p.battery_low_percent)
    bad("battery_critical/percent", "must not be above battery_low/percent");
}

json safetyJson(const SafetyParams& params) {
  SafetyParams p = params;
  json j = json::object();
  for (const Keys& k : keysOf(p))
    j[k.name] = {{k.threshold, *k.value}, {"action", to_string(*k.action)}};
  j["battery"] = {{"capacity_wh", p.battery.capacity_wh},
                  {"initial_percent", p.battery.initial_percent},
                  {"hover_power_w", p.battery.hover_power_w},
                  {"power_per_mps2_w", p.battery.power_per_mps2_w},
                  {"charge_percent_per_min", p.battery.charge_percent_per_min}};
  return j;
}

SafetyMonitor::SafetyMonitor(const SafetyParams& params, const Eigen::Vector3d& fence_min,
                             const Eigen::Vector3d& fence_max, double default_top_margin_m)
    : p_(params),
      min_(fence_min),
      max_(fence_max),
      max_alt_(params.max_altitude_m > 0 ? params.max_altitude_m
                                         : fence_max.z() - default_top_margin_m) {}

FailsafeAction SafetyMonitor::actionFor(Failsafe f) const {
  switch (f) {
    case Failsafe::kGeofence:
      return p_.geofence_action;
    case Failsafe::kAltitude:
      return p_.altitude_action;
    case Failsafe::kClearance:
      return p_.clearance_action;
    case Failsafe::kSensorDropout:
      return p_.sensor_action;
    case Failsafe::kPlanner:
      return p_.planner_action;
    case Failsafe::kBatteryLow:
      return p_.battery_low_action;
    case Failsafe::kBatteryCritical:
      return p_.battery_critical_action;
  }
  return FailsafeAction::kReport;
}

bool SafetyMonitor::outside(const Eigen::Vector3d& p) const {
  const double m = p_.geofence_margin_m;
  for (int i = 0; i < 2; ++i)
    if (p[i] < min_[i] + m || p[i] > max_[i] - m) return true;
  return p.z() > max_.z() - m;
}

Eigen::Vector3d SafetyMonitor::clampInside(const Eigen::Vector3d& p, double extra) const {
  Eigen::Vector3d q = p;
  const double m = p_.geofence_margin_m + extra;
  for (int i = 0; i < 2; ++i) {
    const double lo = min_[i] + m, hi = max_[i] - m;
    q[i] = lo <= hi ? std::clamp(q[i], lo, hi) : 0.5 * (min_[i] + max_[i]);
  }
  q.z() = std::min(q.z(), std::min(max_alt_, max_.z() - p_.geofence_margin_m) - extra);
  return q;
}

void SafetyMonitor::set(std::vector<SafetyEvent>& out, Failsafe f, bool on,
                        const std::string& raise_text, const std::string& clear_text, json data) {
  bool& a = active_[static_cast<int>(f)];
  if (a == on) return;
  a = on;
  SafetyEvent e;
  e.kind = f;
  e.raised = on;
  e.action = actionFor(f);
  e.message = on ? raise_text : clear_text;
  data["failsafe"] = to_string(f);
  data["action"] = to_string(e.action);
  data["raised"] = on;
  e.data = std::move(data);
  out.push_back(std::move(e));
}

std::vector<SafetyEvent> SafetyMonitor::check(const SafetyInputs& in) {
  std::vector<SafetyEvent> out;
  const Eigen::Vector3d& p = in.position_m;
  const bool fl = in.flying;

  // Geofence: horizontally, and the fence's ceiling.
  {
    const double m = p_.geofence_margin_m;
    double inside = 1e9;  // distance to the nearest side, negative beyond
    for (int i = 0; i < 2; ++i) inside = std::min({inside, p[i] - min_[i], max_[i] - p[i]});
    inside = std::min(inside, max_.z() - p.z());
    const bool breach = fl && inside < m;
    set(out, Failsafe::kGeofence, breach,
        "Geofence: " +
            (inside < 0 ? f1(-inside) + " m beyond the fence"
                        : "within " + f1(std::max(inside, 0.0)) + " m of the fence") +
            "; stopping",
        "Back inside the geofence.", {{"distance_inside_m", inside}, {"margin_m", m}});
  }
  // Altitude.
  set(out, Failsafe::kAltitude, fl && p.z() > max_alt_,
      "Altitude " + f1(p.z()) + " m is above the " + f1(max_alt_) + " m limit; stopping",
      "Below the altitude limit again.", {{"altitude_m", p.z()}, {"max_altitude_m", max_alt_}});

  // Clearance to tracked people (an event: the planner is what keeps away).
  {
    double nearest = 1e9;
    for (const auto& q : in.people) nearest = std::min(nearest, (q - p.head<2>()).norm());
    const bool near = fl && nearest < p_.min_person_clearance_m;
    if (near) min_clearance_seen_m_ = std::min(min_clearance_seen_m_, nearest);
    set(out, Failsafe::kClearance, near,
        "A person is " + f1(nearest) + " m from me, inside the " + f1(p_.min_person_clearance_m) +
            " m I keep",
        "Clear of people again (closest " + f1(min_clearance_seen_m_) + " m).",
        {{"distance_m", near ? json(nearest) : json(min_clearance_seen_m_)},
         {"min_m", p_.min_person_clearance_m}});
    if (!near) min_clearance_seen_m_ = 1e9;
  }

  // Sensor dropout: no depth frame for longer than the timeout.
  {
    const double gap = in.t_s - in.last_frame_s;
    set(out, Failsafe::kSensorDropout, fl && gap > p_.sensor_timeout_s,
        "No depth frames for " + f1(gap) + " s: I cannot see obstacles", "Depth frames are back.",
        {{"gap_s", gap}, {"timeout_s", p_.sensor_timeout_s}});
  }

  // Planner failure: braking with no safe trajectory for too long.
  {
    if (fl && in.planner_braking) {
      if (braking_since_s_ < 0) braking_since_s_ = in.t_s;
    } else {
      braking_since_s_ = -1.0;
    }
    const double for_s = braking_since_s_ < 0 ? 0.0 : in.t_s - braking_since_s_;
    set(out, Failsafe::kPlanner, for_s >= p_.planner_timeout_s,
        "No safe trajectory for " + f1(for_s) + " s: the way is blocked",
        "The planner has a safe trajectory again.", {{"timeout_s", p_.planner_timeout_s}});
  }

  // Battery: low, then critical (both stay raised until charged above them).
  const double b = in.battery_percent;
  const double shown = std::floor(b * 10.0) / 10.0;  // 29.96 is said 29.9, below 30
  set(out, Failsafe::kBatteryLow, b < p_.battery_low_percent, "Battery low: " + f1(shown) + " %",
      "Battery above " + f0(p_.battery_low_percent) + " % again.",
      {{"percent", b}, {"threshold_percent", p_.battery_low_percent}});
  set(out, Failsafe::kBatteryCritical, b < p_.battery_critical_percent,
      "Battery critical: " + f1(shown) + " %",
      "Battery above " + f0(p_.battery_critical_percent) + " % again.",
      {{"percent", b}, {"threshold_percent", p_.battery_critical_percent}});
  return out;
}

}  // namespace sf::skills
