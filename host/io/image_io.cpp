#include "io/image_io.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <ImfArray.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIO.h>
#include <ImfOutputFile.h>
#include <stb_image_write.h>

#include "common/error.h"
#include "io/write_file.h"

namespace subcull {

namespace {

Imf::FrameBuffer frame_buffer(const Image& image, float* base) {
  Imf::FrameBuffer fb;
  const std::size_t xs = sizeof(glm::vec4), ys = xs * image.width;
  const char* names[4] = {"R", "G", "B", "A"};
  for (int c = 0; c < 4; ++c)
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(base + c), xs, ys));
  return fb;
}

// OpenEXR's output through a CheckedFile, so that every write and the close are checked.
class ExrStream : public Imf::OStream {
 public:
  explicit ExrStream(CheckedFile& file) : Imf::OStream(file.name().c_str()), file_(file) {}
  void write(const char c[], int n) override { file_.write(c, std::size_t(n)); }
  std::uint64_t tellp() override { return file_.position(); }
  void seekp(std::uint64_t pos) override { file_.seek(pos); }

 private:
  CheckedFile& file_;
};

float linear_to_srgb(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

void write_exr(const std::filesystem::path& path, const Image& image) {
  CheckedFile out(path);
  try {
    ExrStream stream(out);
    Imf::Header header(int(image.width), int(image.height));
    for (const char* c : {"R", "G", "B", "A"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(stream, header);
    file.setFrameBuffer(frame_buffer(image, const_cast<float*>(&image.pixels[0].x)));
    file.writePixels(int(image.height));
  } catch (const RuntimeError&) {
    throw;  // the file's own "cannot write: REASON"
  } catch (const std::exception& e) {
    throw RuntimeError(path.string() + ": cannot write EXR: " + e.what());
  }
  out.close();  // after OutputFile has written its offset table
}

Image read_exr(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    Image image(std::uint32_t(dw.max.x - dw.min.x + 1), std::uint32_t(dw.max.y - dw.min.y + 1));
    Imf::FrameBuffer fb;
    const std::size_t xs = sizeof(glm::vec4), ys = xs * image.width;
    char* base = reinterpret_cast<char*>(&image.pixels[0].x) - (dw.min.x * xs + dw.min.y * ys);
    const char* names[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c)
      fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xs, ys, 1, 1,
                                     c == 3 ? 1.0 : 0.0));
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return image;
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": cannot read EXR: " + e.what());
  }
}

void write_png(const std::filesystem::path& path, const Image& image, float exposure) {
  std::vector<std::uint8_t> bytes(std::size_t(image.width) * image.height * 3);
  for (std::size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      bytes[i * 3 + c] =
          std::uint8_t(std::lround(255.0f * linear_to_srgb(exposure * image.pixels[i][c])));
  write_png_rgb(path, image.width, image.height, bytes);
}

void write_png_rgb(const std::filesystem::path& path, std::uint32_t width, std::uint32_t height,
                   std::span<const std::uint8_t> rgb) {
  // Encoded in memory, then written by write_file(), which sees a failure at close.
  std::string encoded;
  auto append = [](void* context, void* data, int size) {
    static_cast<std::string*>(context)->append(static_cast<const char*>(data), std::size_t(size));
  };
  if (rgb.size() < std::size_t(width) * height * 3 ||
      !stbi_write_png_to_func(append, &encoded, int(width), int(height), 3, rgb.data(), int(width * 3)))
    throw RuntimeError(path.string() + ": cannot write PNG: encoding failed");
  write_file(path, encoded);
}

Image heatmap(const std::vector<float>& values, std::uint32_t width, std::uint32_t height,
              float max_value) {
  if (max_value <= 0.0f)
    for (float v : values) max_value = std::max(max_value, v);
  if (max_value <= 0.0f) max_value = 1.0f;
  // A short piecewise-linear ramp through black, blue, magenta, orange, yellow-white
  // ("inferno"-like), in linear values so write_png's sRGB curve shows it as intended.
  static const glm::vec3 ramp[] = {{0.0f, 0.0f, 0.0f},   {0.02f, 0.01f, 0.25f},
                                   {0.35f, 0.02f, 0.35f}, {0.9f, 0.2f, 0.05f},
                                   {1.0f, 0.7f, 0.1f},    {1.0f, 1.0f, 0.8f}};
  constexpr int n = int(std::size(ramp)) - 1;
  Image image(width, height);
  for (std::size_t i = 0; i < image.pixels.size() && i < values.size(); ++i) {
    const float x = std::clamp(values[i] / max_value, 0.0f, 1.0f) * float(n);
    const int k = std::min(int(x), n - 1);
    image.pixels[i] = glm::vec4(glm::mix(ramp[k], ramp[k + 1], x - float(k)), 1.0f);
  }
  return image;
}

}  // namespace subcull
