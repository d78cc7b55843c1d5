// image_io_test.cpp: EXR round trip and errors, the PNG preview, the heatmap ramp.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "io/image_io.h"
#include "decode_png.h"
#include "test_support.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;

std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint32_t big_endian32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return (std::uint32_t(b[at]) << 24) | (std::uint32_t(b[at + 1]) << 16) |
         (std::uint32_t(b[at + 2]) << 8) | std::uint32_t(b[at + 3]);
}

using test::decode_png;
using test::Rgb8;

float luminance(const glm::vec3& c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

// A non-square image whose every channel of every pixel differs, with values that
// are not exactly representable in half floats (so a half-float writer would fail).
Image distinct_image(std::uint32_t w, std::uint32_t h) {
  Image image(w, h);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const float i = float(y * w + x);
      image.at(x, y) = glm::vec4(0.001f + i * 1.0001f, -0.5f - i * 0.3333f, 1e-3f * i + 7.125e-5f,
                                 0.01f + i * 0.0123f);
    }
  return image;
}

TEST(ImageIo, ExrRoundTripIsExact) {
  const fs::path dir = test::temp_dir("io_exr_round_trip");
  const fs::path file = dir / "image.exr";
  const Image image = distinct_image(5, 3);
  write_exr(file, image);
  ASSERT_TRUE(fs::exists(file));
  const Image back = read_exr(file);
  EXPECT_EQ(back.width, 5u);
  EXPECT_EQ(back.height, 3u);
  ASSERT_EQ(back.pixels.size(), image.pixels.size());
  for (std::uint32_t y = 0; y < 3; ++y)
    for (std::uint32_t x = 0; x < 5; ++x)
      for (int c = 0; c < 4; ++c)
        EXPECT_EQ(back.at(x, y)[c], image.at(x, y)[c]) << "pixel (" << x << ", " << y
                                                        << ") channel " << c;
}

TEST(ImageIo, ExrRoundTripKeepsSpecialValuesAndOrientation) {
  const fs::path dir = test::temp_dir("io_exr_special");
  const fs::path file = dir / "special.exr";
  Image image(1, 2);
  image.at(0, 0) = glm::vec4(0.0f, 65504.0f, 1e30f, 1.0f);  // top row
  image.at(0, 1) = glm::vec4(-0.0f, 1e-30f, 3.0f, 0.0f);    // bottom row
  write_exr(file, image);
  const Image back = read_exr(file);
  ASSERT_EQ(back.width, 1u);
  ASSERT_EQ(back.height, 2u);
  EXPECT_EQ(back.at(0, 0), image.at(0, 0));
  EXPECT_EQ(back.at(0, 1).y, 1e-30f);
  EXPECT_EQ(back.at(0, 1).z, 3.0f);
  EXPECT_EQ(back.at(0, 1).w, 0.0f);
}

TEST(ImageIo, ReadExrOfAnRgbFileHasAlphaOne) {
  // An RGB-only file written with OpenEXR directly: read_exr fills alpha with 1.
  const fs::path file = test::temp_dir("io_exr_rgb") / "rgb.exr";
  constexpr int w = 3, h = 2;
  std::vector<float> rgb(w * h * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = 0.5f + float(i);
  {
    Imf::Header header(w, h);
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile out(file.c_str(), header);
    Imf::FrameBuffer fb;
    const char* names[3] = {"R", "G", "B"};
    for (int c = 0; c < 3; ++c)
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(rgb.data() + c),
                                     3 * sizeof(float), 3 * sizeof(float) * w));
    out.setFrameBuffer(fb);
    out.writePixels(h);
  }
  const Image back = read_exr(file);
  ASSERT_EQ(back.width, std::uint32_t(w));
  ASSERT_EQ(back.height, std::uint32_t(h));
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      const std::size_t i = (std::size_t(y) * w + x) * 3;
      EXPECT_EQ(back.at(x, y), glm::vec4(rgb[i], rgb[i + 1], rgb[i + 2], 1.0f)) << x << ", " << y;
    }
}

TEST(ImageIo, ReadExrOfMissingFileThrowsInputErrorNamingIt) {
  const fs::path file = test::temp_dir("io_exr_missing") / "no_such_image.exr";
  try {
    read_exr(file);
    FAIL() << "read_exr of a missing file returned";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

TEST(ImageIo, ReadExrOfGarbageThrowsInputErrorNamingIt) {
  const fs::path dir = test::temp_dir("io_exr_garbage");
  for (const std::string& content :
       {std::string("this is not an OpenEXR file at all, just some text\n"),
        std::string("\x76\x2f\x31\x01\x02\x00\x00\x00garbage after the magic", 31), std::string()}) {
    const fs::path file = dir / "garbage.exr";
    {
      std::ofstream out(file, std::ios::binary);
      out << content;
    }
    try {
      read_exr(file);
      FAIL() << "read_exr of garbage returned (content size " << content.size() << ")";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    }
  }
}

TEST(ImageIo, WritePngHasSignatureAndIhdrSize) {
  const fs::path dir = test::temp_dir("io_png");
  const fs::path file = dir / "preview.png";
  Image image(7, 3);
  write_png(file, image);
  const std::vector<std::uint8_t> bytes = read_bytes(file);
  ASSERT_GE(bytes.size(), 33u);
  const std::uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_EQ(std::memcmp(bytes.data(), signature, 8), 0);
  EXPECT_EQ(big_endian32(bytes, 8), 13u);  // IHDR length
  EXPECT_EQ(std::memcmp(bytes.data() + 12, "IHDR", 4), 0);
  EXPECT_EQ(big_endian32(bytes, 16), 7u);  // width
  EXPECT_EQ(big_endian32(bytes, 20), 3u);  // height
  EXPECT_EQ(bytes[24], 8u);                // bit depth
}

TEST(ImageIo, WritePngIsClampedSrgb) {
  const fs::path dir = test::temp_dir("io_png_values");
  const fs::path file = dir / "values.png";
  Image image(4, 1);
  image.at(0, 0) = glm::vec4(0.0f, 1.0f, 0.5f, 1.0f);
  image.at(1, 0) = glm::vec4(-3.0f, 20.0f, 0.002f, 1.0f);  // clamped; linear segment
  image.at(2, 0) = glm::vec4(0.25f, 0.25f, 0.25f, 1.0f);
  image.at(3, 0) = glm::vec4(0.25f, 0.0f, 0.0f, 1.0f);
  write_png(file, image);
  const Rgb8 png = decode_png(file);
  ASSERT_EQ(png.width, 4);
  ASSERT_EQ(png.height, 1);
  auto srgb8 = [](float v) {
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(double(v), 1.0 / 2.4) - 0.055;
    return int(std::lround(255.0 * s));
  };
  EXPECT_EQ(png.rgb[0], 0);
  EXPECT_EQ(png.rgb[1], 255);
  EXPECT_EQ(png.rgb[2], srgb8(0.5f));  // 188
  EXPECT_EQ(png.rgb[3], 0);
  EXPECT_EQ(png.rgb[4], 255);
  EXPECT_EQ(png.rgb[5], srgb8(0.002f));
  EXPECT_EQ(png.rgb[6], srgb8(0.25f));
  // Exposure scales before the curve: 0.25 * 2 = 0.5.
  write_png(file, image, 2.0f);
  const Rgb8 exposed = decode_png(file);
  ASSERT_EQ(exposed.width, 4);
  EXPECT_EQ(exposed.rgb[9], srgb8(0.5f));
  EXPECT_EQ(exposed.rgb[10], 0);
}

TEST(ImageIo, HeatmapZeroIsBlackAndMaxIsTheRampTop) {
  const std::vector<float> values = {0.0f, 10.0f, 5.0f, 2.5f};
  const Image h = heatmap(values, 2, 2);
  ASSERT_EQ(h.width, 2u);
  ASSERT_EQ(h.height, 2u);
  EXPECT_EQ(h.at(0, 0), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  // The top of the ramp: bright, near white (yellow-white).
  const glm::vec4 top = h.at(1, 0);
  EXPECT_EQ(top.w, 1.0f);
  EXPECT_GT(luminance(glm::vec3(top)), 0.9f);
  EXPECT_GE(top.x, 0.95f);
  EXPECT_GE(top.y, 0.95f);
  // An explicit max: 10 of 20 is no longer the top; 20 and above are.
  const Image h2 = heatmap({10.0f, 20.0f, 40.0f, 0.0f}, 2, 2, 20.0f);
  EXPECT_LT(luminance(glm::vec3(h2.at(0, 0))), luminance(glm::vec3(top)));
  EXPECT_EQ(h2.at(1, 0), top);
  EXPECT_EQ(h2.at(0, 1), top);  // clamped
  EXPECT_EQ(h2.at(1, 1), glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  // All zero: black everywhere (no division by zero).
  const Image zero = heatmap({0.0f, 0.0f}, 2, 1);
  for (const glm::vec4& p : zero.pixels) EXPECT_EQ(p, glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
}

TEST(ImageIo, HeatmapLuminanceIsMonotone) {
  constexpr std::uint32_t n = 257;
  std::vector<float> values(n);
  for (std::uint32_t i = 0; i < n; ++i) values[i] = float(i);
  const Image h = heatmap(values, n, 1);
  ASSERT_EQ(h.pixels.size(), n);
  float previous = -1.0f;
  for (std::uint32_t i = 0; i < n; ++i) {
    const glm::vec4 p = h.pixels[i];
    EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) << i;
    EXPECT_GE(p.x, 0.0f);
    EXPECT_GE(p.y, 0.0f);
    EXPECT_GE(p.z, 0.0f);
    EXPECT_EQ(p.w, 1.0f);
    const float l = luminance(glm::vec3(p));
    EXPECT_GE(l, previous) << "luminance drops at value " << i;
    previous = l;
  }
  EXPECT_LT(luminance(glm::vec3(h.pixels[n / 4])), luminance(glm::vec3(h.pixels[3 * n / 4])));
}

}  // namespace
}  // namespace subcull
