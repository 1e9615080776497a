#pragma once
// PNG files through libpng: 16-bit grey (depth in mm, instance ids) and 8-bit RGB.

#include "planner_core/sensor/image.hpp"

#include <cstdint>
#include <string>

namespace sf::io {

/// Writes a 1-channel 16-bit or a 3-channel 8-bit image. Throws std::runtime_error.
void writePng(const std::string& path, const sensor::Image<std::uint16_t>& image);
void writePng(const std::string& path, const sensor::Image<std::uint8_t>& image);

/// Reads a 16-bit grey PNG written by writePng. Throws std::runtime_error.
sensor::Image<std::uint16_t> readPng16(const std::string& path);

}  // namespace sf::io
