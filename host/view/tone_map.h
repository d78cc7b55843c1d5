// tone_map.h: the bytes the viewer shows: write_png's tone mapping (clamp to [0, 1],
// the sRGB curve, rounded to 8 bits) bit for bit, but without a pow() per channel, so
// a window and a PNG of the same image hold the same bytes.
#pragma once
#include <array>
#include <cstdint>
#include <span>

#include "io/image_io.h"

namespace subcull::view {

// The tone mapping of write_png (exposure 1), the slow way: the reference.
std::uint8_t srgb8_reference(float linear);

// The same function as 255 thresholds: the byte is the number of thresholds at or
// below the value (NaN: 0).
class Srgb8Encoder {
 public:
  Srgb8Encoder();
  std::uint8_t operator()(float linear) const;

 private:
  std::array<float, 255> lowest_;  // lowest_[k - 1]: the smallest float that maps to k
};

enum class PixelOrder { rgba, bgra };

// 4 bytes per pixel (alpha 255) into `out` (at least 4 * pixels bytes), rows top down.
void tone_map(const Image& image, std::span<std::uint8_t> out, PixelOrder order, std::uint32_t threads = 0);

}  // namespace subcull::view
