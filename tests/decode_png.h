// decode_png.h: a PNG decoded to 8-bit RGB (stb_image), for the tests that check the
// written previews and heatmaps.
#pragma once
#include <cstdint>
#include <filesystem>
#include <vector>

#include <stb/stb_image.h>

namespace subcull::test {

struct Rgb8 {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3, row by row; empty on failure
};

inline Rgb8 decode_png(const std::filesystem::path& path) {
  Rgb8 out;
  int channels = 0;
  stbi_uc* data = stbi_load(path.c_str(), &out.width, &out.height, &channels, 3);
  if (!data) return {};
  out.rgb.assign(data, data + std::size_t(out.width) * std::size_t(out.height) * 3);
  stbi_image_free(data);
  return out;
}

}  // namespace subcull::test
