#include "app/png_io.hpp"

#include "server/agent/atomic_file.hpp"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <vector>

namespace sf::io {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// libpng reports errors by longjmp to the png_jmpbuf set in each function below;
// nothing with a destructor is created between setjmp and the libpng calls.

template <typename T>
void write(const std::string& path, const sensor::Image<T>& image, int bit_depth, int color_type) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) throw std::runtime_error("cannot write " + path);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("libpng: out of memory");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("libpng failed to write " + path);
  }
  {
    png_init_io(png, f.get());
    png_set_compression_level(png, 3);
    png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
                 static_cast<png_uint_32>(image.height), bit_depth, color_type, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    if (bit_depth == 16) png_set_swap(png);  // PNG is big-endian; our buffer is host order
    const std::size_t row = static_cast<std::size_t>(image.width) * image.channels;
    for (int v = 0; v < image.height; ++v)
      png_write_row(png, reinterpret_cast<png_const_bytep>(image.data.data() + row * v));
    png_write_end(png, nullptr);
  }
  png_destroy_write_struct(&png, &info);
}

}  // namespace

void writePng(const std::string& path, const sensor::Image<std::uint16_t>& image) {
  if (image.channels != 1) throw std::invalid_argument("16-bit PNGs are written as one channel");
  server::writeAtomically(path, [&](const std::filesystem::path& tmp) {
    write(tmp.string(), image, 16, PNG_COLOR_TYPE_GRAY);
  });
}

void writePng(const std::string& path, const sensor::Image<std::uint8_t>& image) {
  if (image.channels != 3 && image.channels != 1)
    throw std::invalid_argument("8-bit PNGs are written as 1 or 3 channels");
  server::writeAtomically(path, [&](const std::filesystem::path& tmp) {
    write(tmp.string(), image, 8, image.channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY);
  });
}

sensor::Image<std::uint16_t> readPng16(const std::string& path) {
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) throw std::runtime_error("cannot read " + path);
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!info) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw std::runtime_error("libpng: out of memory");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw std::runtime_error("libpng failed to read " + path);
  }
  png_init_io(png, f.get());
  png_read_info(png, info);
  const volatile bool is_gray16 =
      png_get_bit_depth(png, info) == 16 && png_get_color_type(png, info) == PNG_COLOR_TYPE_GRAY;
  sensor::Image<std::uint16_t> out;
  if (is_gray16) {
    out = sensor::Image<std::uint16_t>(static_cast<int>(png_get_image_width(png, info)),
                                       static_cast<int>(png_get_image_height(png, info)));
    // A new jump target: `out` is not modified after it, only the pixels it owns.
    if (setjmp(png_jmpbuf(png))) {
      png_destroy_read_struct(&png, &info, nullptr);
      throw std::runtime_error("libpng failed to read " + path);
    }
    png_set_swap(png);
    for (int v = 0; v < out.height; ++v)
      png_read_row(
          png,
          reinterpret_cast<png_bytep>(out.data.data() + static_cast<std::size_t>(v) * out.width),
          nullptr);
  }
  png_destroy_read_struct(&png, &info, nullptr);
  if (!is_gray16) throw std::runtime_error(path + " is not a 16-bit grey PNG");
  return out;
}

}  // namespace sf::io
