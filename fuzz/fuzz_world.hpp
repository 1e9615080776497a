#pragma once
// What the fuzz targets share: a corridor world to validate against, a vehicle
// (landed or flying, chosen by the input), and a check that stops the fuzzer
// with a message when a property every input must keep is broken.

#include "skills/script.hpp"
#include "skills/skill_library.hpp"

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace sf::fuzz {

inline const skills::WorldInfo& world() {
  static const skills::WorldInfo w = [] {
    skills::WorldInfo i;
    i.geofence = {{0, -2, 0}, {15, 2, 3}};
    i.landmarks = {{"start", {0.5, 0, 1.2}, "where it starts"},
                   {"middle_of_corridor", {7.5, 0, 1.2}, "halfway"},
                   {"end_of_corridor", {14.5, 0, 1.2}, "the far end"}};
    return i;
  }();
  return w;
}

inline skills::VehicleSnapshot vehicle(bool flying) {
  skills::VehicleSnapshot v;
  v.flying = flying;
  v.position_m = flying ? Eigen::Vector3d(3, 0.5, 1.2) : Eigen::Vector3d(0.5, 0, 0);
  v.home_m = {0.5, 0, 0};
  return v;
}

[[noreturn]] inline void broken(const char* what) {
  std::fprintf(stderr, "property broken: %s\n", what);
  std::abort();
}

/// A validated script names only vetted skills and keeps to the limits.
inline void checkValidated(const skills::ValidationResult& r, const skills::ScriptLimits& limits) {
  if (!r.ok()) {
    if (!r.steps.empty()) broken("a refused script still has steps");
    return;
  }
  if (r.steps.empty()) broken("an accepted script has no steps");
  if (r.steps.size() > static_cast<std::size_t>(limits.max_steps)) broken("too many steps");
  if (!(r.expected_duration_s >= 0 && r.expected_duration_s <= limits.max_duration_s))
    broken("expected duration out of the limit");
  for (const auto& s : r.steps)
    if (!skills::findSkill(s.skill)) broken("a step names a skill outside the library");
}

}  // namespace sf::fuzz
