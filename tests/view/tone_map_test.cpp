// tone_map_test.cpp: the viewer's display bytes are write_png's, bit for bit: the
// threshold encoder against the pow() curve near every byte boundary (derived from the
// inverse sRGB curve) and on a sweep, and tone_map() against a PNG write_png made.
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <stb/stb_image.h>

#include "common/error.h"
#include "io/image_io.h"
#include "test_support.h"
#include "view/tone_map.h"

namespace subcull::view {
namespace {

// The linear value whose sRGB encoding is s (the inverse curve), in double.
double srgb_to_linear(double s) { return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4); }

TEST(ToneMap, EncoderEqualsTheCurveAtEveryByteBoundary) {
  const Srgb8Encoder encode;
  for (int k = 1; k <= 255; ++k) {
    // The byte changes from k - 1 to k where 255 * srgb(v) crosses k - 0.5.
    const float boundary = float(srgb_to_linear((k - 0.5) / 255.0));
    const std::uint32_t bits = std::bit_cast<std::uint32_t>(boundary);
    bool saw_below = false, saw_above = false;
    for (std::uint32_t b = bits - 4000; b <= bits + 4000; ++b) {
      const float v = std::bit_cast<float>(b);
      const std::uint8_t expected = srgb8_reference(v);
      ASSERT_EQ(encode(v), expected) << "v = " << v << " near byte " << k;
      saw_below |= expected == k - 1;
      saw_above |= expected == k;
    }
    EXPECT_TRUE(saw_below && saw_above) << "the window around byte " << k << " misses its boundary";
  }
}

TEST(ToneMap, EncoderEqualsTheCurveOnASweepAndOutsideTheRange) {
  const Srgb8Encoder encode;
  const std::uint32_t one = std::bit_cast<std::uint32_t>(1.0f);
  for (std::uint32_t b = 0; b <= one; b += 257) {
    const float v = std::bit_cast<float>(b);
    ASSERT_EQ(encode(v), srgb8_reference(v)) << v;
  }
  const float inf = std::numeric_limits<float>::infinity();
  EXPECT_EQ(encode(-1.0f), 0);
  EXPECT_EQ(encode(-0.0f), 0);
  EXPECT_EQ(encode(0.0f), 0);
  EXPECT_EQ(encode(1.0f), 255);
  EXPECT_EQ(encode(7.5f), 255);
  EXPECT_EQ(encode(inf), 255);
  EXPECT_EQ(encode(-inf), 0);
  EXPECT_EQ(encode(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(encode(0.5f), 188);  // sRGB(0.5) = 0.7354 -> 187.5 -> 188
}

TEST(ToneMap, BytesAreThoseOfThePngWriter) {
  Image image(123, 77);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.1f, 1.3f);
  for (std::size_t i = 0; i < image.pixels.size(); ++i)
    image.pixels[i] = i % 3 ? glm::vec4(u(rng), u(rng), u(rng), 1.0f)
                            : glm::vec4(float(i) / float(image.pixels.size()), 0.25f, 1e-4f * float(i % 97), 1.0f);
  const auto dir = test::temp_dir("view_tone_map");
  write_png(dir / "ref.png", image);
  int w = 0, h = 0, channels = 0;
  stbi_uc* png = stbi_load((dir / "ref.png").c_str(), &w, &h, &channels, 4);
  ASSERT_NE(png, nullptr);
  ASSERT_EQ(w, 123);
  ASSERT_EQ(h, 77);
  std::vector<std::uint8_t> rgba(image.pixels.size() * 4), bgra(rgba.size());
  tone_map(image, rgba, PixelOrder::rgba, 2);
  tone_map(image, bgra, PixelOrder::bgra, 1);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      differ += rgba[4 * i + c] != png[4 * i + c];
      differ += bgra[4 * i + 2 - c] != png[4 * i + c];
    }
  stbi_image_free(png);
  EXPECT_EQ(differ, 0u);
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    ASSERT_EQ(rgba[4 * i + 3], 255);
    ASSERT_EQ(bgra[4 * i + 3], 255);
  }
  std::vector<std::uint8_t> small(rgba.size() - 1);
  EXPECT_THROW(tone_map(image, small, PixelOrder::rgba), RuntimeError);
}

}  // namespace
}  // namespace subcull::view
