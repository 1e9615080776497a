#pragma once
// Deterministic random numbers (simulator noise, SimDetector). The generators and the
// Gaussian are written here (not taken from <random>'s distributions) so that a
// seed gives the same stream on every standard library.

#include <cmath>
#include <cstdint>

namespace sf::util {

/// SplitMix64 finalizer: a good 64-bit mix, used to derive independent seeds.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// Seed for stream `stream` of item `index` under `seed` (e.g. frame k's noise).
constexpr std::uint64_t deriveSeed(std::uint64_t seed, std::uint64_t index, std::uint64_t stream) {
  return mix64(mix64(seed ^ 0x9e3779b97f4a7c15ULL) + mix64(index * 0xd1b54a32d192ed03ULL + stream));
}

/// SplitMix64 generator (Steele, Lea, Flood 2014): tiny state, passes BigCrush.
class Rng {
 public:
  explicit constexpr Rng(std::uint64_t seed) : state_(seed) {}

  constexpr std::uint64_t next() {
    state_ += 0x9e3779b97f4a7c15ULL;
    return mix64(state_);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Standard normal by the Box–Muller transform.
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sigma) { return mean + sigma * normal(); }
  /// Poisson-distributed count with the given mean (Knuth; for small means).
  int poisson(double mean) {
    const double limit = std::exp(-mean);
    int k = 0;
    double p = uniform();
    while (p > limit) {
      ++k;
      p *= uniform();
    }
    return k;
  }

 private:
  std::uint64_t state_;
};

/// Standard-normal quantiles at (k + 0.5) / 65536, k = 0..65535: a 16-bit random
/// index gives a Gaussian sample in one table read. The per-pixel depth noise
/// uses it; its variance is 0.9997 (tails beyond 4.2 sigma are cut).
const float* normalQuantileTable();

}  // namespace sf::util
