#include "planner_core/util/rng.hpp"

#include <array>
#include <cmath>

namespace sf::util {
namespace {

double normalCdf(double x) {
  return 0.5 * std::erfc(-x / std::sqrt(2.0));
}

// Inverts the normal CDF by bisection: slow but unconditionally robust, and run
// once for the table.
double normalQuantile(double p) {
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 64; ++i) {
    const double mid = 0.5 * (lo + hi);
    (normalCdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct QuantileTable {
  std::array<float, 65536> values{};
  QuantileTable() {
    for (int k = 0; k < 32768; ++k) {
      const auto x = static_cast<float>(normalQuantile((k + 0.5) / 65536.0));
      values[k] = x;
      values[65535 - k] = -x;  // exact symmetry: the table's mean is 0
    }
  }
};

}  // namespace

const float* normalQuantileTable() {
  static const QuantileTable table;
  return table.values.data();
}

}  // namespace sf::util
