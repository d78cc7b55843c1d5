// tfx_loader_test.cpp: TressFX .tfx files (3.0 and 4.0) written by the test, their bad
// variants, and the shared ponytail / testhair1 assets.
#include <cmath>
#include <cstring>
#include <limits>

#include "scene/hair.h"
#include "scene/manifest.h"
#include "scene_test_util.h"

namespace subcull::test {
namespace {

void put_u32(std::vector<std::uint8_t>& bytes, std::size_t at, std::uint32_t v) {
  if (bytes.size() < at + 4) bytes.resize(at + 4);
  std::memcpy(bytes.data() + at, &v, 4);
}
void put_f32(std::vector<std::uint8_t>& bytes, std::size_t at, float v) {
  if (bytes.size() < at + 4) bytes.resize(at + 4);
  std::memcpy(bytes.data() + at, &v, 4);
}

// A .tfx file of `strands` x `vertices` points (point j of strand s at (s, j, s * j)).
// Version 3: positions at byte 296 as float3; version 4: a 160-byte header, positions
// at `v4_offset` as float4 (w = 1).
std::vector<std::uint8_t> tfx_bytes(float version, std::uint32_t strands, std::uint32_t vertices,
                                    std::uint32_t v4_offset = 160) {
  std::vector<std::uint8_t> b;
  put_f32(b, 0, version);
  put_u32(b, 4, strands);
  put_u32(b, 8, vertices);
  const bool v4 = version == 4.0f;
  if (v4) put_u32(b, 12, v4_offset);
  const std::size_t offset = v4 ? v4_offset : 296;
  const std::size_t stride = v4 ? 16 : 12;
  b.resize(offset, 0);
  for (std::uint32_t s = 0; s < strands; ++s) {
    for (std::uint32_t j = 0; j < vertices; ++j) {
      const std::size_t at = offset + (std::size_t(s) * vertices + j) * stride;
      put_f32(b, at, float(s));
      put_f32(b, at + 4, float(j));
      put_f32(b, at + 8, float(s * j));
      if (v4) put_f32(b, at + 12, 1.0f);
    }
  }
  return b;
}

fs::path write_tfx(const fs::path& dir, const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const fs::path p = dir / name;
  write_file(p, bytes);
  return p;
}

void expect_points(const Strands& s, std::uint32_t strands, std::uint32_t vertices) {
  ASSERT_EQ(s.vertices_per_strand, vertices);
  ASSERT_EQ(s.strand_count(), strands);
  for (std::uint32_t k = 0; k < strands; ++k) {
    for (std::uint32_t j = 0; j < vertices; ++j) {
      ASSERT_EQ(s.strand(k)[j], glm::vec3(float(k), float(j), float(k * j)));
    }
  }
}

TEST(TfxLoader, ReadsVersion3And4) {
  const fs::path dir = temp_dir("tfx_ok");
  expect_points(load_tfx(write_tfx(dir, "a.tfx", tfx_bytes(3.0f, 5, 4))), 5, 4);
  expect_points(load_tfx(write_tfx(dir, "b.tfx", tfx_bytes(4.0f, 3, 8))), 3, 8);
  // Positions further on (other attributes before them), and trailing data after them.
  std::vector<std::uint8_t> later = tfx_bytes(4.0f, 2, 6, 512);
  later.resize(later.size() + 100, 0xAB);
  expect_points(load_tfx(write_tfx(dir, "c.tfx", later)), 2, 6);
}

TEST(TfxLoader, LoadSceneTessellatesRibbons) {
  const fs::path dir = temp_dir("tfx_scene");
  const fs::path file = write_tfx(dir, "h.tfx", tfx_bytes(3.0f, 7, 5));
  const Scene s = load_scene(file);
  EXPECT_EQ(s.triangle_count(), 7u * 4u * 2u);
  EXPECT_EQ(s.dropped_triangles, 0u);
  EXPECT_EQ(s.source, file.string());
  EXPECT_EQ(s.environment, glm::vec3(1.0f));  // no light of its own
  // Strand k's segments are sqrt(1 + k^2) long: the median of the 28 is strand 3's,
  // sqrt(10), and the default width a tenth of it.
  EXPECT_NEAR(glm::length(s.positions[1] - s.positions[0]), 0.1f * std::sqrt(10.0f), 1e-6f);
}

TEST(TfxLoader, BadFilesFailWithOneLine) {
  const fs::path dir = temp_dir("tfx_bad");
  expect_input_error(write_tfx(dir, "empty.tfx", {}), "truncated");
  expect_input_error(write_tfx(dir, "short.tfx", {0, 0, 0x40, 0x40, 1, 0}), "truncated");
  std::vector<std::uint8_t> v4_short = tfx_bytes(4.0f, 1, 2);
  v4_short.resize(100);
  expect_input_error(write_tfx(dir, "v4_short.tfx", v4_short), "truncated");

  std::vector<std::uint8_t> cut = tfx_bytes(3.0f, 10, 4);
  cut.resize(cut.size() - 1);
  expect_input_error(write_tfx(dir, "cut.tfx", cut), "need");
  // Counts whose product overflows 32 bits and any file size.
  std::vector<std::uint8_t> huge = tfx_bytes(3.0f, 1, 2);
  put_u32(huge, 4, 0xFFFFFFFFu);
  put_u32(huge, 8, 0xFFFFFFFFu);
  expect_input_error(write_tfx(dir, "huge.tfx", huge), "need");
  std::vector<std::uint8_t> far = tfx_bytes(4.0f, 1, 2);
  put_u32(far, 12, 0xFFFFFFF0u);
  expect_input_error(write_tfx(dir, "far.tfx", far), "need");
  expect_input_error(write_tfx(dir, "inside.tfx", tfx_bytes(4.0f, 4, 4, 100)), "inside the header");

  expect_input_error(write_tfx(dir, "v2.tfx", tfx_bytes(2.0f, 1, 2)), "unknown .tfx version");
  expect_input_error(write_tfx(dir, "vnan.tfx", tfx_bytes(std::nanf(""), 1, 2)), "unknown .tfx version");
  expect_input_error(write_tfx(dir, "none.tfx", tfx_bytes(3.0f, 0, 4)), "no strands");
  expect_input_error(write_tfx(dir, "one.tfx", tfx_bytes(3.0f, 4, 1)), "at least 2");

  std::vector<std::uint8_t> nan = tfx_bytes(3.0f, 3, 4);
  put_f32(nan, 296 + (1 * 4 + 2) * 12 + 4, std::nanf(""));
  expect_input_error(write_tfx(dir, "nan.tfx", nan), "non-finite position at strand 1, vertex 2");
  std::vector<std::uint8_t> inf = tfx_bytes(4.0f, 3, 4);
  put_f32(inf, 160, std::numeric_limits<float>::infinity());
  expect_input_error(write_tfx(dir, "inf.tfx", inf), "non-finite position at strand 0, vertex 0");
  // All points of every strand in one place: no length to tessellate.
  std::vector<std::uint8_t> flat = tfx_bytes(3.0f, 2, 3);
  for (std::size_t at = 296; at < flat.size(); ++at) flat[at] = 0;
  expect_input_error(write_tfx(dir, "flat.tfx", flat), "no length");
}

TEST(TfxLoader, SharedPonytailMatchesItsRibbonGlb) {
  SUBCULL_REQUIRE_SHARED_SCENE(dir, "hair_tressfx_ponytail");
  Strands all;
  for (const char* f : {"back.tfx", "front_top.tfx", "side.tfx", "tail.tfx"}) {
    const Strands s = load_tfx(dir / f);
    EXPECT_EQ(s.vertices_per_strand, 16u) << f;
    append_strands(all, s, dir / f);
  }
  // 147,990 ribbon triangles in the shared .glb = 4,933 strands x 15 segments x 2.
  EXPECT_EQ(all.strand_count(), 4933u);
  EXPECT_EQ(hair_triangle_count(all.strand_count(), 16, HairOptions{}), 147990u);
  const Scene glb = load_scene(dir / "ponytail_ribbons.glb");
  EXPECT_EQ(glb.triangle_count(), 147990u);
  // Same width as the .glb's (0.1 x the median segment): the median distance between
  // the .glb's vertex pairs (2 vertices per strand point, 4,933 x 16 x 2 of them).
  ASSERT_EQ(glb.positions.size(), all.points.size() * 2);
  std::vector<float> pair;
  for (std::size_t v = 0; v + 1 < glb.positions.size(); v += 2) {
    pair.push_back(glm::length(glb.positions[v + 1] - glb.positions[v]));
  }
  std::nth_element(pair.begin(), pair.begin() + std::ptrdiff_t(pair.size() / 2), pair.end());
  EXPECT_NEAR(pair[pair.size() / 2], hair_width(all, HairOptions{}), 1e-3f * hair_width(all, HairOptions{}));

  // Every triangle of our ribbons with 2 follow hairs lies within width/2 of its strand.
  HairOptions o;
  o.follow = 2;
  const float width = hair_width(all, o);
  const Strands with_follow = add_follow_hairs(all, o);
  ASSERT_EQ(with_follow.strand_count(), 3u * 4933u);
  Scene s;
  s.materials = {Material{}};
  tessellate_hair(with_follow, width, o.shape, o.sides, glm::vec3(0.0f, 60.0f, 20.0f), 0, s);
  ASSERT_EQ(s.triangle_count(), 3u * 147990u);
  double worst = 0.0;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    const glm::vec3* p = with_follow.strand(t / 30);
    const std::size_t i = (t % 30) / 2;
    const glm::dvec3 a(p[i]), ab = glm::dvec3(p[i + 1]) - a;
    for (int k = 0; k < 3; ++k) {
      const glm::dvec3 q = glm::dvec3(s.positions[s.triangles[t][k]]) - a;
      const double u = std::clamp(glm::dot(q, ab) / std::max(glm::dot(ab, ab), 1e-30), 0.0, 1.0);
      worst = std::max(worst, glm::length(q - u * ab));
    }
  }
  // Up to the float rounding of p +- (width / 2) side at coordinates of up to ~130.
  float largest = 0.0f;
  for (const glm::vec3& p : s.positions) largest = std::max({largest, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
  EXPECT_LE(worst, 0.5 * double(width) + 4.0 * double(largest) * 0x1p-23);
  EXPECT_GE(worst, 0.45 * double(width));
}

TEST(TfxLoader, SharedTestHair1AndThe7MEntry) {
  SUBCULL_REQUIRE_SHARED_SCENE(file, "hair_tressfx_testhair1/TestHair1.tfx");
  const Strands s = load_tfx(file);
  EXPECT_EQ(s.strand_count(), 10027u);
  EXPECT_EQ(s.vertices_per_strand, 4u);
  EXPECT_EQ(load_scene(file).triangle_count(), 60162u);  // the shared .glb's count
  // ponytail-7m: at least the paper's 7 M triangles (counted, not built: CI stays lean).
  const Manifest m = load_manifest(default_manifest_path(), fs::path(SUBCULL_SHARED_SCENES));
  const ManifestEntry* e = m.find("ponytail-7m");
  ASSERT_NE(e, nullptr);
  EXPECT_GE(hair_triangle_count(4933, 16, e->hair), 7000000u);
}

}  // namespace
}  // namespace subcull::test
