// The voice route's audio decoding: any bytes as a WAV file. Either audio
// (16 kHz mono, not empty, within the length limit) or an AudioError.
#include "server/agent/audio.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const sf::server::Audio a = sf::server::decodeWav(bytes, 2.0);
    if (a.rate_hz != 16000 || a.seconds() > 2.0 + 0.01) {
      std::fprintf(stderr, "property broken: %d Hz, %.3f s\n", a.rate_hz, a.seconds());
      std::abort();
    }
  } catch (const sf::server::AudioError&) {
  }
  return 0;
}
