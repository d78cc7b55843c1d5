// ray_files_test.cpp: the binary ray and hit files of `subcull trace`.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "io/ray_files.h"
#include "test_support.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::vector<gpu::Ray> sample_rays() {
  std::vector<gpu::Ray> rays;
  for (int i = 0; i < 9; ++i) {
    gpu::Ray r{};
    r.origin = glm::vec3(float(i) * 0.5f, -1.25f * float(i), 3.0f + 1e-3f * float(i));
    r.tmin = 1e-4f * float(i);
    r.dir = glm::vec3(0.3f, -0.7f + 0.01f * float(i), float(i % 3) - 1.0f);
    r.tmax = i == 4 ? kInf : 10.0f + float(i);
    rays.push_back(r);
  }
  return rays;
}

std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& path, const void* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary);
  out.write(static_cast<const char*>(data), std::streamsize(size));
}

// The InputError message of read_rays(path), or "" when it does not throw one.
std::string read_rays_error(const fs::path& path) {
  try {
    read_rays(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(RayFiles, RaysRoundTripBitExactInTheDocumentedLayout) {
  const fs::path file = test::temp_dir("io_rays_round_trip") / "rays.bin";
  const std::vector<gpu::Ray> rays = sample_rays();
  write_rays(file, rays);
  // No header: 8 float32 per ray in the order origin xyz, tmin, direction xyz, tmax.
  const std::vector<std::uint8_t> bytes = read_bytes(file);
  ASSERT_EQ(bytes.size(), rays.size() * 32);
  float first[8];
  std::memcpy(first + 0, bytes.data() + 32, sizeof first);  // ray 1
  EXPECT_EQ(first[0], rays[1].origin.x);
  EXPECT_EQ(first[1], rays[1].origin.y);
  EXPECT_EQ(first[2], rays[1].origin.z);
  EXPECT_EQ(first[3], rays[1].tmin);
  EXPECT_EQ(first[4], rays[1].dir.x);
  EXPECT_EQ(first[5], rays[1].dir.y);
  EXPECT_EQ(first[6], rays[1].dir.z);
  EXPECT_EQ(first[7], rays[1].tmax);

  const std::vector<gpu::Ray> back = read_rays(file);
  ASSERT_EQ(back.size(), rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i)
    EXPECT_EQ(std::memcmp(&back[i], &rays[i], sizeof(gpu::Ray)), 0) << "ray " << i;
}

TEST(RayFiles, EmptyRayFileIsNoRays) {
  const fs::path file = test::temp_dir("io_rays_empty") / "empty.bin";
  write_rays(file, {});
  EXPECT_TRUE(fs::exists(file));
  EXPECT_EQ(fs::file_size(file), 0u);
  EXPECT_TRUE(read_rays(file).empty());
}

TEST(RayFiles, MissingRayFileIsInputErrorNamingIt) {
  const fs::path file = test::temp_dir("io_rays_missing") / "absent_rays.bin";
  const std::string error = read_rays_error(file);
  EXPECT_TRUE(contains(error, file.string())) << "message: '" << error << "'";
}

TEST(RayFiles, ARayFileThatIsNoRegularFileIsInputErrorSayingSo) {
  // A folder, a device: they exist, so "no such file" would mislead.
  const std::filesystem::path folder = test::temp_dir("ray_files_folder");
  for (const std::filesystem::path& path : {folder, std::filesystem::path("/dev/zero")}) {
    if (!std::filesystem::exists(path)) continue;
    try {
      read_rays(path);
      ADD_FAILURE() << path << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), path.string() + ": not a regular file");
    }
  }
}

TEST(RayFiles, SizeNotAMultipleOf32IsInputErrorNamingTheFile) {
  const fs::path dir = test::temp_dir("io_rays_size");
  const std::vector<gpu::Ray> rays = sample_rays();
  for (std::size_t size : {std::size_t(1), std::size_t(31), std::size_t(33), std::size_t(32 * 3 - 4)}) {
    const fs::path file = dir / ("rays_" + std::to_string(size) + ".bin");
    write_bytes(file, rays.data(), size);
    const std::string error = read_rays_error(file);
    EXPECT_TRUE(contains(error, file.string())) << size << ": '" << error << "'";
    EXPECT_TRUE(contains(error, std::to_string(size))) << size << ": '" << error << "'";
  }
}

TEST(RayFiles, InvalidRayIsInputErrorNamingTheFileAndTheIndex) {
  const fs::path dir = test::temp_dir("io_rays_invalid");
  struct Case {
    const char* what;
    void (*spoil)(gpu::Ray&);
  };
  const Case cases[] = {
      {"nan_origin", [](gpu::Ray& r) { r.origin.y = kNaN; }},
      {"inf_origin", [](gpu::Ray& r) { r.origin.x = -kInf; }},
      {"zero_direction", [](gpu::Ray& r) { r.dir = glm::vec3(0.0f); }},
      {"nan_direction", [](gpu::Ray& r) { r.dir.z = kNaN; }},
      {"tmin_above_tmax", [](gpu::Ray& r) { r.tmin = 2.0f; r.tmax = 1.0f; }},
      {"nan_tmax", [](gpu::Ray& r) { r.tmax = kNaN; }},
      {"nan_tmin", [](gpu::Ray& r) { r.tmin = kNaN; }},
      // Nonzero, but only subnormal: the GPU flushes it to a zero direction.
      {"subnormal_direction",
       [](gpu::Ray& r) { r.dir = glm::vec3(std::numeric_limits<float>::min() / 2, -0.0f, 0.0f); }},
  };
  for (const Case& c : cases) {
    std::vector<gpu::Ray> rays = sample_rays();
    const std::size_t bad = 6;
    c.spoil(rays[bad]);
    const fs::path file = dir / (std::string(c.what) + ".bin");
    write_rays(file, rays);
    const std::string error = read_rays_error(file);
    EXPECT_TRUE(contains(error, file.string())) << c.what << ": '" << error << "'";
    EXPECT_TRUE(contains(error, "ray 6")) << c.what << ": '" << error << "'";
    EXPECT_FALSE(contains(error, "ray 0")) << c.what << ": '" << error << "'";
  }
}

TEST(RayFiles, BorderlineValidRaysAreAccepted) {
  const fs::path file = test::temp_dir("io_rays_borderline") / "ok.bin";
  std::vector<gpu::Ray> rays(3);
  rays[0] = gpu::Ray{glm::vec3(0.0f), 1.0f, glm::vec3(0.0f, 0.0f, 1e-30f), 1.0f};  // tmin == tmax
  rays[1] = gpu::Ray{glm::vec3(1.0f), 0.0f, glm::vec3(-1.0f, 0.0f, 0.0f), kInf};   // open ended
  rays[2] = gpu::Ray{glm::vec3(-5.0f), 0.0f, glm::vec3(0.0f, 2.0f, 0.0f), 0.0f};
  write_rays(file, rays);
  std::vector<gpu::Ray> back;
  ASSERT_NO_THROW(back = read_rays(file));
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[1].tmax, kInf);
}

// Subnormal components read as zeros of their sign (what the device computes with);
// every other value is kept bit for bit.
TEST(RayFiles, SubnormalValuesReadAsSignedZeros) {
  const fs::path file = test::temp_dir("io_rays_subnormal") / "sub.bin";
  const float sub = std::numeric_limits<float>::denorm_min();
  const float normal_min = std::numeric_limits<float>::min();
  write_rays(file, std::vector<gpu::Ray>{{glm::vec3(sub, -sub, normal_min), sub,
                                          glm::vec3(-normal_min / 4, 1.0f, -sub), 1.0f}});
  const std::vector<gpu::Ray> back = read_rays(file);
  ASSERT_EQ(back.size(), 1u);
  const gpu::Ray& r = back[0];
  EXPECT_EQ(r.origin.x, 0.0f);
  EXPECT_FALSE(std::signbit(r.origin.x));
  EXPECT_EQ(r.origin.y, 0.0f);
  EXPECT_TRUE(std::signbit(r.origin.y));
  EXPECT_EQ(r.origin.z, normal_min);
  EXPECT_EQ(r.tmin, 0.0f);
  EXPECT_EQ(r.dir.x, 0.0f);
  EXPECT_TRUE(std::signbit(r.dir.x));
  EXPECT_EQ(r.dir.y, 1.0f);
  EXPECT_TRUE(std::signbit(r.dir.z));
  EXPECT_EQ(r.tmax, 1.0f);
}

TEST(RayFiles, HitsRoundTripBitExact) {
  const fs::path file = test::temp_dir("io_hits_round_trip") / "hits.bin";
  const std::vector<gpu::Hit> hits = {{1.5f, 0u, 0.25f, 0.5f},
                                      {kInf, gpu::SC_NO_HIT, 0.0f, 0.0f},
                                      {3e-7f, 123456789u, 1.0f, 0.0f},
                                      {42.0f, 0xFFFFFFFEu, 0.125f, 0.875f}};
  write_hits(file, hits);
  const std::vector<std::uint8_t> bytes = read_bytes(file);
  ASSERT_EQ(bytes.size(), hits.size() * 16);
  // float32 t, uint32 triangle, float32 u, v
  std::uint32_t prim = 0;
  float t = 0.0f;
  std::memcpy(&t, bytes.data() + 16, 4);
  std::memcpy(&prim, bytes.data() + 20, 4);
  EXPECT_EQ(t, kInf);
  EXPECT_EQ(prim, 0xFFFFFFFFu);

  const std::vector<gpu::Hit> back = read_hits(file);
  ASSERT_EQ(back.size(), hits.size());
  for (std::size_t i = 0; i < hits.size(); ++i) {
    EXPECT_EQ(back[i].t, hits[i].t) << i;
    EXPECT_EQ(back[i].prim, hits[i].prim) << i;
    EXPECT_EQ(back[i].u, hits[i].u) << i;
    EXPECT_EQ(back[i].v, hits[i].v) << i;
  }
}

TEST(RayFiles, HitFileOfWrongSizeIsInputError) {
  const fs::path file = test::temp_dir("io_hits_size") / "hits.bin";
  const char bytes[20] = {};
  write_bytes(file, bytes, sizeof bytes);
  try {
    read_hits(file);
    FAIL() << "read_hits of a 20-byte file returned";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), file.string())) << e.what();
  }
}

}  // namespace
}  // namespace subcull
