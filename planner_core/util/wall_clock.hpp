#pragma once
// Wall-clock safety nets (the planner's time limits) are there for a machine
// that stalls, never to shape results: those come from deterministic budgets.
// Instrumented builds (ASan + UBSan) run ten to thirty times slower, so their
// safety nets are scaled up by SAFEFLIGHT_WALL_CLOCK_SCALE (set by CMake with
// SAFEFLIGHT_SANITIZE) and a seed still gives the same flight.

namespace sf::util {

#ifdef SAFEFLIGHT_WALL_CLOCK_SCALE
inline constexpr double kWallClockScale = SAFEFLIGHT_WALL_CLOCK_SCALE;
#else
inline constexpr double kWallClockScale = 1.0;
#endif

}  // namespace sf::util
