#pragma once
// A minimal owning image: row-major, interleaved channels.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sf::sensor {

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<T> data;

  Image() = default;
  Image(int w, int h, int c = 1, T fill = T{})
      : width(w), height(h), channels(c), data(static_cast<std::size_t>(w) * h * c, fill) {}

  std::size_t index(int u, int v, int ch = 0) const {
    return (static_cast<std::size_t>(v) * width + u) * channels + ch;
  }
  T& at(int u, int v, int ch = 0) { return data[index(u, v, ch)]; }
  const T& at(int u, int v, int ch = 0) const { return data[index(u, v, ch)]; }
  bool empty() const { return data.empty(); }
};

using DepthImageMm = Image<std::uint16_t>;  ///< depth along the optical axis, mm; 0 = invalid
using RgbImage = Image<std::uint8_t>;       ///< 3 channels, R G B

}  // namespace sf::sensor
