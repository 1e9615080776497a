#pragma once
// The --detector option of every command that flies the simulator:
// sim | sim-realistic | udepth (docs/perception.md says what each is).

#include "app/cli.hpp"
#include "vehicle/sim_vehicle.hpp"

#include <string>

namespace sf::app {

inline constexpr const char* kDetectorHelp =
    "sim (SimDetector, the scenario's noise), sim-realistic (SimDetector calibrated\n"
    "to the paper's NanoDet) or udepth (the depth-only UDepthDetector)";

/// The detector named by option `name` (a UsageError names the choices).
inline vehicle::SimDetectorKind detectorOption(const cli::ArgParser& p,
                                               const std::string& name = "detector") {
  const std::string v = p.get(name);
  if (auto k = vehicle::simDetectorKindFromString(v)) return *k;
  throw cli::UsageError("--" + name + " must be sim, sim-realistic or udepth, not '" + v + "'");
}

}  // namespace sf::app
