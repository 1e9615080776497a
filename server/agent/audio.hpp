#pragma once
// WAV audio for the voice route: reading RIFF/WAVE PCM (8/16/24/32-bit integer
// or 32-bit float, any channel count and rate), mixed down to mono and
// resampled to 16 kHz for the recognizers; and writing it back.

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace sf::server {

/// Audio that cannot be used; the message says why, for the user.
class AudioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Audio {
  int rate_hz = 16000;
  std::vector<std::int16_t> samples;  ///< mono
  int source_rate_hz = 0;
  int source_channels = 0;
  /// The speech's level over the steady noise under it, in dB, as
  /// trimAndNormalize() measured it before changing the level; infinity when
  /// no noise was measured (exact silence between the words, or not measured).
  double snr_db = std::numeric_limits<double>::infinity();
  double seconds() const { return rate_hz ? static_cast<double>(samples.size()) / rate_hz : 0.0; }
};

/// Decodes WAV bytes to 16 kHz mono. Throws AudioError for anything else
/// (not RIFF/WAVE, compressed, truncated, empty, longer than max_seconds).
Audio decodeWav(std::string_view bytes, double max_seconds = 30.0);

/// Band-limited resampling (windowed sinc) of mono samples.
std::vector<std::int16_t> resample(const std::vector<std::int16_t>& in, int from_hz, int to_hz);

/// Speech made ready for a recognizer: the silence (or steady noise) before
/// and after the words cut to 0.25 s, found from 20 ms frames' energy against
/// the quietest tenth of the recording; then the level scaled so that the
/// loudest 0.1 % of samples reach half of full scale (gain 0.1 to 30).
/// Sets audio.snr_db: the mean energy of the speech frames over the floor's.
void trimAndNormalize(Audio& audio);

/// 16-bit PCM mono WAV bytes.
std::string encodeWav(const std::vector<std::int16_t>& samples, int rate_hz);

}  // namespace sf::server
