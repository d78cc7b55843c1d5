// scale_test.cpp: the renderers do not depend on the scene's units. Scaling a scene by
// a power of two scales every float of the tracer exactly (products and sums of
// quantities of one unit round alike at any power-of-two scale), as long as nothing
// adds an absolute length: the BVH, the masks, every ray and every hit scale, and the
// image stays the same bit for bit. Before the ray offsets followed the triangle's
// magnitude (offset_origin()'s scale), a scene in metres of 1 cm came out brighter
// (its bounce rays started 15 um off a surface), and one of 1e10 black where lit (its
// normals overflowed).
#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "path_shading.h"
#include "render_test_support.h"
#include "stats/stats.h"

namespace subcull {
namespace {

namespace sh = gpu::shading;
using test::RenderGpuTest;

// The default scene with every position (and its camera) times 2^k.
Scene scaled_default_scene(int k) {
  Scene scene = make_default_scene();
  const float s = std::ldexp(1.0f, k);
  for (glm::vec3& p : scene.positions) p *= s;
  scene.camera->position *= s;
  scene.camera->target *= s;
  return scene;
}

CullData r4_culling(const WideBvh& bvh) {
  CullConfig c;
  c.res = 4;
  return build_cull_data(bvh, c);
}

RenderSettings small_settings() {
  RenderSettings st;
  st.width = 40;
  st.height = 24;
  st.spp = 2;
  st.max_depth = 4;
  st.seed = 3;
  return st;
}

// The powers of two tried: the default scene's coordinates (up to 20) stay within
// [kMinSceneMagnitude, kMaxCoordinate] at each.
constexpr int kScales[] = {-30, -9, 11, 26};

void expect_same_counters(const RenderResult& a, const RenderResult& b, int k) {
  for (std::uint32_t kind = 0; kind < gpu::SC_RAY_KIND_COUNT; ++kind)
    EXPECT_EQ(a.counters[kind], b.counters[kind]) << "2^" << k << ", ray kind " << kind;
}

TEST(SceneScale, ThePowersOfTwoTriedAreWithinTheSupportedRange) {
  const Aabb b = make_default_scene().bounds();
  const glm::vec3 m = glm::max(glm::abs(b.lo), glm::abs(b.hi));
  const float largest = std::max({m.x, m.y, m.z});
  for (int k : kScales) {
    EXPECT_LE(std::ldexp(largest, k), kMaxCoordinate) << k;
    EXPECT_GE(std::ldexp(largest, k), kMinSceneMagnitude) << k;
  }
}

// The CPU renderer, with and without culling: the same image bit for bit and the same
// traversal (every counter) at every scale.
TEST(SceneScale, CpuRenderIsTheSameAtEveryPowerOfTwoScale) {
  const RenderSettings st = small_settings();
  const Scene unit = scaled_default_scene(0);
  const WideBvh unit_bvh = build_wide_bvh(unit);
  const CullData unit_cull = r4_culling(unit_bvh);
  const RenderResult plain = render_cpu(unit, unit_bvh, st);
  const RenderResult culled = render_cpu(unit, unit_bvh, st, {}, &unit_cull);
  ASSERT_GT(plain.counters[gpu::SC_RAY_KIND_SHADOW].rays, 0u);
  ASSERT_GT(test::channel_stats(plain.image).mean[0], 0.05) << "a dark image";
  for (int k : kScales) {
    SCOPED_TRACE("scale 2^" + std::to_string(k));
    const Scene scene = scaled_default_scene(k);
    const WideBvh bvh = build_wide_bvh(scene);
    const CullData cull = r4_culling(bvh);
    const RenderResult p = render_cpu(scene, bvh, st);
    const RenderResult c = render_cpu(scene, bvh, st, {}, &cull);
    EXPECT_TRUE(test::bit_identical(p.image, plain.image));
    EXPECT_TRUE(test::bit_identical(c.image, plain.image));
    expect_same_counters(p, plain, k);
    expect_same_counters(c, culled, k);
  }
}

// The stats ray set: the diffuse bounces' and the aimed rays' origins scale exactly,
// their directions stay.
TEST(SceneScale, StatsRaysScaleExactly) {
  const Scene unit = scaled_default_scene(0);
  const StatsRays base = make_stats_rays(unit, build_wide_bvh(unit), 48, 27, 7, 2);
  ASSERT_GT(base.diffuse.size(), 100u);
  for (int k : kScales) {
    const Scene scene = scaled_default_scene(k);
    const StatsRays rays = make_stats_rays(scene, build_wide_bvh(scene), 48, 27, 7, 2);
    ASSERT_EQ(rays.primary.size(), base.primary.size());
    ASSERT_EQ(rays.diffuse.size(), base.diffuse.size()) << k;
    std::size_t same = 0;
    for (std::size_t i = 0; i < rays.diffuse.size(); ++i)
      same += rays.diffuse[i].origin == std::ldexp(1.0f, k) * base.diffuse[i].origin &&
              rays.diffuse[i].dir == base.diffuse[i].dir;
    EXPECT_EQ(same, rays.diffuse.size()) << "scale 2^" << k;
    // The aimed rays (points on a sphere around the scene, aimed at its surface) too.
    const std::vector<gpu::Ray> aimed = make_aimed_rays(scene, 500, 4), unit_aimed = make_aimed_rays(unit, 500, 4);
    std::size_t same_aimed = 0;
    for (std::size_t i = 0; i < aimed.size(); ++i)
      same_aimed += aimed[i].origin == std::ldexp(1.0f, k) * unit_aimed[i].origin && aimed[i].dir == unit_aimed[i].dir;
    EXPECT_EQ(same_aimed, aimed.size()) << "scale 2^" << k;
  }
}

// The GPU renderer (lavapipe): the same at every scale too.
TEST_F(RenderGpuTest, GpuRenderIsTheSameAtEveryPowerOfTwoScale) {
  const RenderSettings st = small_settings();
  const Scene unit = scaled_default_scene(0);
  const WideBvh unit_bvh = build_wide_bvh(unit);
  const CullData unit_cull = r4_culling(unit_bvh);
  const RenderResult base = render_gpu(ctx(), unit, unit_bvh, st, {}, &unit_cull);
  for (int k : {kScales[0], kScales[3]}) {
    SCOPED_TRACE("scale 2^" + std::to_string(k));
    const Scene scene = scaled_default_scene(k);
    const WideBvh bvh = build_wide_bvh(scene);
    const CullData cull = r4_culling(bvh);
    const RenderResult r = render_gpu(ctx(), scene, bvh, st, {}, &cull);
    EXPECT_TRUE(test::bit_identical(r.image, base.image));
    expect_same_counters(r, base, k);
  }
}

// The brightest emission loading allows (kMaxRadiance) seen directly, through bounces
// and by next-event estimation, summed over many samples: the image stays finite.
TEST(SceneScale, TheLargestRadianceLeavesTheImageFinite) {
  Scene scene;
  scene.materials.push_back(Material{});
  Material hot;
  hot.emission = glm::vec3(kMaxRadiance);
  scene.materials.push_back(hot);
  test::add_box(scene, 1.0f, 0);
  const std::uint32_t a = test::add_vertex(scene, {-0.5f, 0.9f, -0.5f});
  const std::uint32_t b = test::add_vertex(scene, {0.5f, 0.9f, -0.5f});
  const std::uint32_t c = test::add_vertex(scene, {0.0f, 0.9f, 0.5f});
  test::add_triangle(scene, a, b, c, 1);
  scene.camera = test::look_at({0.0f, -0.5f, 0.9f}, {0.0f, 0.9f, 0.0f}, 1.5f);
  scene.environment = glm::vec3(kMaxRadiance);
  const WideBvh bvh = build_wide_bvh(scene);
  RenderSettings st = small_settings();
  st.spp = 64;
  const RenderResult r = render_cpu(scene, bvh, st);
  std::size_t finite = 0;
  float brightest = 0.0f;
  for (const glm::vec4& p : r.image.pixels) {
    finite += std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    brightest = std::max(brightest, p.x);
  }
  EXPECT_EQ(finite, r.image.pixels.size());
  EXPECT_GT(brightest, 0.5f * kMaxRadiance) << "the light is in view";
}

// A triangle's unit normal at magnitudes where the plain normalize(cross()) overflows
// (edges of 1e10: |cross|^2 = 1e40) or underflows to zero (edges of 1e-12).
TEST(SceneScale, TriangleNormalsAtAnyMagnitude) {
  for (float s : {1e-12f, 1.0f, 1e10f, 1e18f}) {
    const glm::vec3 n = sh::triangle_normal(glm::vec3(0.0f), glm::vec3(s, 0.0f, 0.0f), glm::vec3(0.0f, s, 0.0f));
    EXPECT_EQ(n, glm::vec3(0.0f, 0.0f, 1.0f)) << s;
  }
  const glm::vec3 plain = glm::normalize(glm::cross(glm::vec3(1e10f, 0, 0), glm::vec3(0, 1e10f, 0)));
  EXPECT_FALSE(plain.z == 1.0f) << "the case the pre-scaling is for";
}

// The offset: 256 ulps away from the surface, or 1/65536 of the triangle's scale for a
// coordinate within 1/32 of it of zero; -0 and the smallest negative floats (whose
// bits, read as a signed int, are near INT_MIN: an overflow in C++ once) take the
// absolute offset.
TEST(SceneScale, OffsetOriginMovesOffTheSurfaceAtAnyScale) {
  const glm::vec3 n(0.0f, 1.0f, 0.0f);
  for (float scale : {1.0f, 0x1p-30f, 0x1p30f}) {
    SCOPED_TRACE(scale);
    const glm::vec3 far = sh::offset_origin(glm::vec3(scale, -scale, 0.5f * scale), n, scale);
    EXPECT_EQ(far.x, scale);  // no normal component: not moved
    EXPECT_EQ(far.y, std::bit_cast<float>(std::bit_cast<std::uint32_t>(-scale) - 256u));  // toward +y
    const glm::vec3 zero = sh::offset_origin(glm::vec3(-0.0f, -0.0f, 0.0f), n, scale);
    EXPECT_EQ(zero.y, scale / 65536.0f);
    EXPECT_EQ(zero.x, 0.0f);
    const float tiny = -std::numeric_limits<float>::denorm_min();
    EXPECT_EQ(sh::offset_origin(glm::vec3(0.0f, tiny, 0.0f), n, scale).y, tiny + scale / 65536.0f);
  }
  EXPECT_EQ(sh::coordinate_scale(glm::vec3(3.0f, -0.5f, 0.0f), glm::vec3(-5.5f, 0.0f, 1.0f), glm::vec3(0.0f)), 4.0f);
  EXPECT_EQ(sh::coordinate_scale(glm::vec3(0.75f), glm::vec3(0.0f), glm::vec3(-0.25f)), 0.5f);
}

}  // namespace
}  // namespace subcull
