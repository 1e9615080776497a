// The builtin interpreter: any text as a request. Never throws; a script it
// proposes is one the validator accepts.
#include "fuzz/fuzz_world.hpp"
#include "skills/interpreter.hpp"

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sf;
  if (size == 0 || size > 4096) return 0;
  const bool flying = data[0] & 1;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  const auto v = fuzz::vehicle(flying);
  const skills::ScriptLimits limits;
  const auto in = skills::interpret(text, fuzz::world(), v, limits);
  if (in.script) {
    const auto r = skills::validateScript(*in.script, fuzz::world(), v, limits);
    if (!r.ok()) fuzz::broken("the interpreter proposed a script the validator refuses");
    fuzz::checkValidated(r, limits);
  }
  if (in.reply.empty()) fuzz::broken("no reply for the user");
  return 0;
}
