// The scenario parser: any bytes as a scenario file. Either a scenario or a
// ScenarioError naming the field; nothing else escapes.
#include "sim/scenario.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const sf::sim::Scenario s = sf::sim::parseScenario(text, "fuzz");
    (void)s;
  } catch (const sf::sim::ScenarioError&) {
  }
  return 0;
}
