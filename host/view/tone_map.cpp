#include "view/tone_map.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "common/error.h"
#include "common/parallel.h"

namespace subcull::view {

std::uint8_t srgb8_reference(float v) {
  if (std::isnan(v)) return 0;
  v = std::clamp(v, 0.0f, 1.0f);
  const float s = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
  return std::uint8_t(std::lround(255.0f * s));
}

Srgb8Encoder::Srgb8Encoder() {
  // The reference is non-decreasing in v, and non-negative floats order like their
  // bits: bisect the bit patterns of [0, 1] for the first value of each byte.
  const std::uint32_t one = std::bit_cast<std::uint32_t>(1.0f);
  for (int k = 1; k <= 255; ++k) {
    std::uint32_t lo = 0, hi = one;  // reference(lo) < k <= reference(hi)
    while (hi - lo > 1) {
      const std::uint32_t mid = lo + (hi - lo) / 2;
      (srgb8_reference(std::bit_cast<float>(mid)) >= k ? hi : lo) = mid;
    }
    lowest_[std::size_t(k - 1)] = std::bit_cast<float>(hi);
  }
}

std::uint8_t Srgb8Encoder::operator()(float v) const {
  if (!(v >= lowest_[0])) return 0;  // also NaN
  return std::uint8_t(std::upper_bound(lowest_.begin(), lowest_.end(), v) - lowest_.begin());
}

void tone_map(const Image& image, std::span<std::uint8_t> out, PixelOrder order, std::uint32_t threads) {
  if (out.size() < image.pixels.size() * 4) throw RuntimeError("tone_map: output too small");
  static const Srgb8Encoder encode;
  const int r = order == PixelOrder::rgba ? 0 : 2, b = 2 - r;
  parallel_for(image.pixels.size(), 4096, threads, [&](std::size_t begin, std::size_t end, std::uint32_t) {
    for (std::size_t i = begin; i < end; ++i) {
      const glm::vec4& p = image.pixels[i];
      std::uint8_t* o = out.data() + 4 * i;
      o[r] = encode(p.x);
      o[1] = encode(p.y);
      o[b] = encode(p.z);
      o[3] = 255;
    }
  });
}

}  // namespace subcull::view
