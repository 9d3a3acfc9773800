#pragma once

// Reading back pictures and files in tests.

#include <cairo.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace dloplan::test {

struct Decoded {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> pixels;  // rows of width × 4 bytes
};

inline Decoded decodePng(const std::filesystem::path& path) {
  const std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create_from_png(path.c_str()), cairo_surface_destroy);
  Decoded d;
  EXPECT_EQ(cairo_surface_status(surface.get()), CAIRO_STATUS_SUCCESS) << path;
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) return d;
  cairo_surface_flush(surface.get());
  d.width = cairo_image_surface_get_width(surface.get());
  d.height = cairo_image_surface_get_height(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  const unsigned char* data = cairo_image_surface_get_data(surface.get());
  for (int y = 0; y < d.height; ++y) {
    d.pixels.insert(d.pixels.end(), data + static_cast<std::ptrdiff_t>(y) * stride,
                    data + static_cast<std::ptrdiff_t>(y) * stride + 4 * d.width);
  }
  return d;
}

inline std::string readBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace dloplan::test
