#pragma once
// Small statistics helpers for benchmark tables.

#include <algorithm>
#include <cmath>
#include <vector>

namespace sf::bench {

/// The q-quantile (0..1) of `values` by nearest rank; 0 for an empty list.
inline double quantile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(
      std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1) + 0.5);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

inline double rms(double sum_sq, std::size_t n) {
  return n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0;
}

}  // namespace sf::bench
