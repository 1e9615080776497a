#include "server/agent/audio.hpp"

#include "planner_core/util/rng.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace sf::server {

namespace {

/// The noise floor's standard deviation, in samples of full scale 32768
/// (about 55 dB below normalized speech; docs/voice.md).
constexpr double kNoiseFloor = 30.0;

std::uint32_t u32(std::string_view b, std::size_t at) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24;
}
std::uint16_t u16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(b[at]) |
                                    static_cast<unsigned char>(b[at + 1]) << 8);
}

/// One sample as a float in [-1, 1].
double sampleAt(const unsigned char* p, int bits, bool is_float) {
  if (is_float) {
    float f;
    std::memcpy(&f, p, 4);
    return std::isfinite(f) ? std::clamp(static_cast<double>(f), -1.0, 1.0) : 0.0;
  }
  switch (bits) {
    case 8:
      return (static_cast<int>(p[0]) - 128) / 128.0;
    case 16:
      return static_cast<std::int16_t>(p[0] | p[1] << 8) / 32768.0;
    case 24: {
      std::int32_t v = p[0] | p[1] << 8 | p[2] << 16;
      if (v & 0x800000) v -= 0x1000000;
      return v / 8388608.0;
    }
    default: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v / 2147483648.0;
    }
  }
}

std::int16_t toPcm(double v) {
  return static_cast<std::int16_t>(std::lround(std::clamp(v, -1.0, 1.0) * 32767.0));
}

}  // namespace

Audio decodeWav(std::string_view b, double max_seconds) {
  if (b.empty()) throw AudioError("the audio is empty");
  if (b.size() < 12 || b.substr(0, 4) != "RIFF" || b.substr(8, 4) != "WAVE")
    throw AudioError(
        "the audio is not a WAV file (RIFF/WAVE); send 16-bit PCM WAV, 16 kHz mono preferred");
  int format = 0, channels = 0, rate = 0, bits = 0;
  std::string_view data;
  bool have_fmt = false, have_data = false;
  for (std::size_t at = 12; at + 8 <= b.size();) {
    const std::string_view id = b.substr(at, 4);
    const std::uint32_t size = u32(b, at + 4);
    const std::size_t body = at + 8;
    const std::size_t avail = std::min<std::size_t>(size, b.size() - body);
    if (id == "fmt ") {
      if (avail < 16) throw AudioError("the WAV file's format chunk is truncated");
      format = u16(b, body);
      channels = u16(b, body + 2);
      rate = static_cast<int>(u32(b, body + 4));
      bits = u16(b, body + 14);
      if (format == 0xFFFE && avail >= 26) format = u16(b, body + 24);  // WAVE_FORMAT_EXTENSIBLE
      have_fmt = true;
    } else if (id == "data") {
      data = b.substr(body, avail);  // a streamed WAV may say 0 or too much: take what is there
      if (size == 0 || size == 0xFFFFFFFF) data = b.substr(body);
      have_data = true;
      break;
    }
    at = body + size + (size & 1);
  }
  if (!have_fmt) throw AudioError("the WAV file has no format chunk");
  if (!have_data) throw AudioError("the WAV file has no data chunk");
  const bool is_float = format == 3 && bits == 32;
  if (!(format == 1 && (bits == 8 || bits == 16 || bits == 24 || bits == 32)) && !is_float)
    throw AudioError("the WAV file is compressed or has " + std::to_string(bits) +
                     "-bit samples (format " + std::to_string(format) +
                     "); send PCM (8/16/24/32-bit) or 32-bit float");
  if (channels < 1 || channels > 8)
    throw AudioError("the WAV file has " + std::to_string(channels) + " channels");
  if (rate < 4000 || rate > 192000)
    throw AudioError("the WAV file's rate is " + std::to_string(rate) +
                     " Hz (4 to 192 kHz are read)");
  const std::size_t frame = static_cast<std::size_t>(channels) * static_cast<std::size_t>(bits / 8);
  const std::size_t frames = data.size() / frame;
  if (frames == 0) throw AudioError("the WAV file holds no samples");
  const double seconds = static_cast<double>(frames) / rate;
  if (seconds > max_seconds) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "the audio is %.1f s long; at most %.0f s are taken", seconds,
                  max_seconds);
    throw AudioError(buf);
  }
  std::vector<std::int16_t> mono(frames);
  const auto* p = reinterpret_cast<const unsigned char*>(data.data());
  for (std::size_t i = 0; i < frames; ++i) {
    double sum = 0.0;
    for (int c = 0; c < channels; ++c)
      sum += sampleAt(p + i * frame + static_cast<std::size_t>(c) * (bits / 8), bits, is_float);
    mono[i] = toPcm(sum / channels);
  }
  Audio a;
  a.source_rate_hz = rate;
  a.source_channels = channels;
  a.samples = rate == 16000 ? std::move(mono) : resample(mono, rate, 16000);
  return a;
}

std::vector<std::int16_t> resample(const std::vector<std::int16_t>& in, int from_hz, int to_hz) {
  if (from_hz == to_hz || in.empty()) return in;
  const double ratio = static_cast<double>(to_hz) / from_hz;
  const double cutoff = std::min(1.0, ratio);  // low-pass below the lower Nyquist
  constexpr int kHalf = 16;                    // kernel half-width, in input samples (scaled)
  const double half = kHalf / cutoff;
  const auto n_out = static_cast<std::size_t>(std::floor(static_cast<double>(in.size()) * ratio));
  std::vector<std::int16_t> out(n_out);
  for (std::size_t j = 0; j < n_out; ++j) {
    const double x = static_cast<double>(j) / ratio;  // position in the input
    const auto lo = static_cast<long>(std::ceil(x - half));
    const auto hi = static_cast<long>(std::floor(x + half));
    double acc = 0.0, wsum = 0.0;
    for (long k = std::max(0L, lo); k <= std::min(static_cast<long>(in.size()) - 1, hi); ++k) {
      const double d = (static_cast<double>(k) - x) * cutoff;
      const double sinc = d == 0.0 ? 1.0 : std::sin(M_PI * d) / (M_PI * d);
      const double win = 0.5 + 0.5 * std::cos(M_PI * d / kHalf);  // Hann
      const double w = sinc * win;
      acc += w * in[static_cast<std::size_t>(k)];
      wsum += w;
    }
    out[j] = toPcm(wsum != 0.0 ? acc / wsum / 32768.0 : 0.0);
  }
  return out;
}

void trimAndNormalize(Audio& audio) {
  auto& x = audio.samples;
  const std::size_t frame = static_cast<std::size_t>(audio.rate_hz / 50);  // 20 ms
  if (frame == 0 || x.size() < 10 * frame) return;
  std::vector<double> energy;
  for (std::size_t at = 0; at + frame <= x.size(); at += frame) {
    double e = 0.0;
    for (std::size_t k = at; k < at + frame; ++k) e += static_cast<double>(x[k]) * x[k];
    energy.push_back(e / static_cast<double>(frame));
  }
  std::vector<double> sorted = energy;
  std::sort(sorted.begin(), sorted.end());
  const double floor = sorted[sorted.size() / 10];
  const double peak = sorted.back();
  // Speech: frames 5 dB above the floor, and not lost in the loudest's tail.
  const double threshold = std::max(floor * 3.0, peak * 1e-4);
  std::size_t first = energy.size(), last = 0;
  for (std::size_t f = 0; f < energy.size(); ++f)
    if (energy[f] > threshold) {
      first = std::min(first, f);
      last = f;
    }
  if (first <= last) {
    // The speech's level over the noise's: the mean of the frames above the
    // threshold, less the floor (what of it is noise), over the floor.
    double speech = 0.0;
    int frames = 0;
    for (std::size_t f = first; f <= last; ++f)
      if (energy[f] > threshold) {
        speech += energy[f];
        ++frames;
      }
    speech /= frames;
    audio.snr_db = floor > 0.0 ? 10.0 * std::log10(std::max(speech - floor, floor) / floor)
                               : std::numeric_limits<double>::infinity();
    const std::size_t margin = 12;  // frames: 0.24 s
    const std::size_t from = (first > margin ? first - margin : 0) * frame;
    const std::size_t to = std::min(x.size(), (last + 1 + margin) * frame);
    x = std::vector<std::int16_t>(x.begin() + static_cast<long>(from),
                                  x.begin() + static_cast<long>(to));
  }
  std::vector<int> mags;
  mags.reserve(x.size());
  for (const std::int16_t s : x) mags.push_back(std::abs(static_cast<int>(s)));
  if (mags.empty()) return;
  const std::size_t q = mags.size() - 1 - mags.size() / 1000;
  std::nth_element(mags.begin(), mags.begin() + static_cast<long>(q), mags.end());
  const double loud = std::max(1, mags[q]);
  const double gain = std::clamp(16384.0 / loud, 0.1, 30.0);
  // A floor of faint noise, as every microphone has: digital silence (exact
  // zeros, as a synthesizer or a muted input gives) made pocketsphinx drop
  // words (docs/voice.md). Deterministic: the same audio, the same floor.
  util::Rng rng(0x9E3779B97F4A7C15ull ^ x.size());
  for (std::int16_t& s : x) {
    // Two uniforms minus one: a triangular dither of standard deviation kNoiseFloor.
    const double d = (rng.uniform() - rng.uniform()) * kNoiseFloor * std::sqrt(6.0);
    s = toPcm((s * gain + d) / 32768.0);
  }
}

std::string encodeWav(const std::vector<std::int16_t>& s, int rate_hz) {
  auto put32 = [](std::string& o, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) o.push_back(static_cast<char>(v >> (8 * i) & 0xFF));
  };
  auto put16 = [](std::string& o, std::uint16_t v) {
    o.push_back(static_cast<char>(v & 0xFF));
    o.push_back(static_cast<char>(v >> 8));
  };
  const auto bytes = static_cast<std::uint32_t>(s.size() * 2);
  std::string o = "RIFF";
  put32(o, 36 + bytes);
  o += "WAVEfmt ";
  put32(o, 16);
  put16(o, 1);
  put16(o, 1);
  put32(o, static_cast<std::uint32_t>(rate_hz));
  put32(o, static_cast<std::uint32_t>(rate_hz * 2));
  put16(o, 2);
  put16(o, 16);
  o += "data";
  put32(o, bytes);
  for (std::int16_t v : s) put16(o, static_cast<std::uint16_t>(v));
  return o;
}

}  // namespace sf::server
