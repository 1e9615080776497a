#pragma once
// The corridor's validation view, written out, for the skill and script tests
// (which check validation, not scenario loading).

#include "skills/skill_library.hpp"

namespace sf::skills::testing {

inline WorldInfo corridor() {
  WorldInfo w;
  w.geofence = {{0, -2, 0}, {15, 2, 3}};
  w.landmarks = {{"start", {0.5, 0, 1.2}, ""}, {"end_of_corridor", {14.5, 0, 1.2}, ""}};
  return w;
}

}  // namespace sf::skills::testing
