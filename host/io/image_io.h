// image_io.h: writing rendered images: linear float OpenEXR and tone-mapped PNG.
#pragma once
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include <glm/glm.hpp>

namespace subcull {

// A linear RGBA float image, row 0 at the top.
struct Image {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<glm::vec4> pixels;

  Image() = default;
  Image(std::uint32_t w, std::uint32_t h) : width(w), height(h), pixels(std::size_t(w) * h) {}
  glm::vec4& at(std::uint32_t x, std::uint32_t y) { return pixels[std::size_t(y) * width + x]; }
  const glm::vec4& at(std::uint32_t x, std::uint32_t y) const {
    return pixels[std::size_t(y) * width + x];
  }
};

// Throws RuntimeError naming the file when it cannot be written.
void write_exr(const std::filesystem::path& path, const Image& image);
// Reads an RGBA (or RGB: alpha = 1) EXR; throws InputError naming the file.
Image read_exr(const std::filesystem::path& path);
// Clamped sRGB PNG after an exposure scale (a preview, not data).
void write_png(const std::filesystem::path& path, const Image& image, float exposure = 1.0f);
// A PNG of 8-bit RGB rows, row 0 at the top (e.g. what a window showed).
void write_png_rgb(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                   std::span<const std::uint8_t> rgb);

// A scalar per pixel (e.g. traversal cost) mapped to a perceptual colour ramp,
// 0 -> dark, max_value -> bright; max_value <= 0: the image's own maximum.
Image heatmap(const std::vector<float>& values, std::uint32_t width, std::uint32_t height,
              float max_value = 0.0f);

}  // namespace subcull
