// The skill-script parser and validator: any bytes as script text, against a
// landed or a flying vehicle. Never throws; what it accepts names only vetted
// skills, keeps to the limits, and is accepted again the same way.
#include "fuzz/fuzz_world.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sf;
  if (size == 0) return 0;
  const bool flying = data[0] & 1;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  skills::ScriptLimits limits;
  limits.max_steps = 50;
  const auto v = fuzz::vehicle(flying);
  const auto r = skills::validateScriptText(text, fuzz::world(), v, limits);
  fuzz::checkValidated(r, limits);
  if (r.ok()) {
    const auto again =
        skills::validateScript(nlohmann::json::parse(text), fuzz::world(), v, limits);
    if (!again.ok() || again.steps.size() != r.steps.size())
      fuzz::broken("an accepted script is not accepted again the same way");
  }
  return 0;
}
