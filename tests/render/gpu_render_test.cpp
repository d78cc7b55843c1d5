// gpu_render_test.cpp: the wavefront renderer (render/gpu_render.h) on lavapipe with
// validation: bit-identical images with culling on and off (and for any batch size),
// fewer intersections with culling, analytic furnace scenes on both renderers, and the
// GPU render against the CPU's (bit for bit on lavapipe).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/buffer.h"
#include "render/lights.h"
#include "render_test_support.h"
#include "test_support.h"

namespace subcull {
namespace {

using test::RenderGpuTest;

constexpr std::uint32_t kPrimary = gpu::SC_RAY_KIND_PRIMARY, kSecondary = gpu::SC_RAY_KIND_SECONDARY,
                        kShadow = gpu::SC_RAY_KIND_SHADOW;

// The built-in scene and its BVH, built once for all GPU tests (gpu_rays.h).
const Scene& default_scene() { return test::default_scene().scene; }
const WideBvh& default_bvh() { return test::default_scene().bvh; }

CullData cull_data(const WideBvh& bvh, RayMaskMode mode, int res = 4,
                   CodebookKind codebook = CodebookKind::optimized, bool compressed = true,
                   bool triangle_masks = false) {
  CullConfig c;
  c.ray_mask = mode;
  c.res = res;
  c.codebook = codebook;
  c.compressed = compressed;
  c.triangle_masks = triangle_masks;
  return build_cull_data(bvh, c);
}

void print_counters(const char* what, const RenderResult& r) {
  const char* kinds[] = {"primary", "secondary", "shadow"};
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k)
    std::printf("  %-22s %-9s %8llu rays %10llu intersections %8llu culled\n", what, kinds[k],
                (unsigned long long)r.counters[k].rays, (unsigned long long)r.counters[k].intersections(),
                (unsigned long long)r.counters[k].children_culled);
}

// The heatmap's per-pixel cost (tests of all its rays, per sample) adds up to the
// counters' intersections of every ray kind: every test is charged to one pixel.
void expect_cost_adds_up_to_the_counters(const std::string& name, const RenderResult& r, std::uint32_t spp) {
  std::uint64_t charged = 0, counted = 0;
  for (float c : r.cost) charged += std::uint64_t(std::llround(double(c) * spp));
  for (const TraceCounters& c : r.counters) counted += c.intersections();
  EXPECT_EQ(charged, counted) << name;
}

// The same image bit for bit (also as EXR files), the same rays of every kind, and
// culling saving intersections of every kind that has rays.
void expect_culling_keeps_the_image(const std::string& name, const RenderResult& off, const RenderResult& on,
                                    std::uint32_t spp) {
  expect_cost_adds_up_to_the_counters(name + " off", off, spp);
  expect_cost_adds_up_to_the_counters(name + " on", on, spp);
  EXPECT_TRUE(test::bit_identical(off.image, on.image)) << name << ": culling changed the image";
  const auto dir = test::temp_dir("render_cull_" + name);
  write_exr(dir / "off.exr", off.image);
  write_exr(dir / "on.exr", on.image);
  EXPECT_TRUE(test::read_file_bytes(dir / "off.exr") == test::read_file_bytes(dir / "on.exr")) << name;
  double cost_off = 0, cost_on = 0;
  for (float c : off.cost) cost_off += c;
  for (float c : on.cost) cost_on += c;
  EXPECT_LT(cost_on, cost_off) << name;
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
    SCOPED_TRACE(name + " ray kind " + std::to_string(k));
    EXPECT_EQ(on.counters[k].rays, off.counters[k].rays);
    EXPECT_EQ(on.counters[k].tri_hits > 0, off.counters[k].tri_hits > 0);
    EXPECT_EQ(off.counters[k].children_culled, 0u);
    if (off.counters[k].rays == 0) continue;
    EXPECT_GT(on.counters[k].children_culled, 0u);
    EXPECT_LT(on.counters[k].intersections(), off.counters[k].intersections());
    EXPECT_LE(on.counters[k].tri_tests, off.counters[k].tri_tests);
  }
}

// Whether two renders are the same bit for bit: the image (naming its first differing
// pixel), the cost buffer and every ray kind's counters.
void expect_same_render(const std::string& name, const RenderResult& a, const RenderResult& b) {
  if (!test::bit_identical(a.image, b.image)) {
    std::size_t i = 0;
    const std::size_t n = std::min(a.image.pixels.size(), b.image.pixels.size());
    while (i < n && std::memcmp(&a.image.pixels[i], &b.image.pixels[i], sizeof(glm::vec4)) == 0) ++i;
    const glm::vec4 p = i < n ? a.image.pixels[i] : glm::vec4(0.0f), q = i < n ? b.image.pixels[i] : glm::vec4(0.0f);
    ADD_FAILURE() << name << ": the images differ, first at pixel " << i << ": (" << p.x << " " << p.y << " " << p.z
                  << ") against (" << q.x << " " << q.y << " " << q.z << ")";
  }
  EXPECT_TRUE(a.cost == b.cost) << name << ": the cost buffers differ";
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k)
    EXPECT_TRUE(a.counters[k] == b.counters[k]) << name << ": the counters of ray kind " << k << " differ";
}

RenderSettings small_settings(std::uint32_t w, std::uint32_t h, std::uint32_t spp, std::uint32_t depth) {
  RenderSettings st;
  st.width = w;
  st.height = h;
  st.spp = spp;
  st.max_depth = depth;
  st.seed = 5;
  return st;
}

TEST_F(RenderGpuTest, DefaultSceneCullingOnAndOffAreBitIdentical) {
  const RenderSettings st = small_settings(96, 54, 2, 4);
  const CullData none = cull_data(default_bvh(), RayMaskMode::none);
  const CullData r4 = cull_data(default_bvh(), RayMaskMode::lut, 4);
  const CullData r6 = cull_data(default_bvh(), RayMaskMode::lut, 6, CodebookKind::frequency);
  const CullData r4_raw = cull_data(default_bvh(), RayMaskMode::lut, 4, CodebookKind::optimized, false);
  const RenderResult off = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &none);
  const RenderResult on4 = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &r4);
  const RenderResult on6 = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &r6);
  const RenderResult on4_raw = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &r4_raw);
  print_counters("default, no culling", off);
  print_counters("default, R4 opt", on4);
  print_counters("default, R6 freq", on6);
  print_counters("default, R4 raw", on4_raw);
  ASSERT_EQ(off.counters[kPrimary].rays, 96u * 54u * 2u);
  EXPECT_GT(off.counters[kShadow].rays, 0u);
  expect_culling_keeps_the_image("default_r4", off, on4, st.spp);
  expect_culling_keeps_the_image("default_r6", off, on6, st.spp);
  expect_culling_keeps_the_image("default_r4_raw", off, on4_raw, st.spp);
  // Raw masks are at least as tight as their codebook patterns.
  EXPECT_LE(on4_raw.counters[kPrimary].intersections(), on4.counters[kPrimary].intersections());
  // The triangle-mask extension: the same image and box work, fewer triangle tests
  // (its counters against the CPU traversal's: GpuTraceTriangleMasks).
  const CullData r4_tri = cull_data(default_bvh(), RayMaskMode::lut, 4, CodebookKind::optimized, true, true);
  const RenderResult on4_tri = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &r4_tri);
  print_counters("default, R4 opt +tri", on4_tri);
  expect_culling_keeps_the_image("default_r4_tri", off, on4_tri, st.spp);
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
    SCOPED_TRACE("ray kind " + std::to_string(k));
    EXPECT_EQ(on4_tri.counters[k].box_tests, on4.counters[k].box_tests);
    EXPECT_EQ(on4_tri.counters[k].children_culled, on4.counters[k].children_culled);
    EXPECT_LT(on4_tri.counters[k].tri_tests, on4.counters[k].tri_tests);
  }
  // And with raw masks: each triangle's own mask after the children's.
  const CullData r4_raw_tri = cull_data(default_bvh(), RayMaskMode::lut, 4, CodebookKind::optimized, false, true);
  const RenderResult on4_raw_tri = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &r4_raw_tri);
  expect_culling_keeps_the_image("default_r4_raw_tri", off, on4_raw_tri, st.spp);
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
    SCOPED_TRACE("raw, ray kind " + std::to_string(k));
    EXPECT_EQ(on4_raw_tri.counters[k].box_tests, on4_raw.counters[k].box_tests);
    EXPECT_LT(on4_raw_tri.counters[k].tri_tests, on4_raw.counters[k].tri_tests);
  }
  const test::ChannelStats s = test::channel_stats(off.image);
  EXPECT_GT(s.mean[0], 0.05) << "a dark image";
}

// The shared testhair1: culling on and off give the same image, and on lavapipe so does
// the CPU renderer with the same culling.
TEST_F(RenderGpuTest, HairSceneCullingOnAndOffAreBitIdentical) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  const Scene scene = load_scene(path);
  const WideBvh bvh = build_wide_bvh(scene);
  const RenderSettings st = small_settings(64, 64, 1, 3);
  const CullData none = cull_data(bvh, RayMaskMode::none);
  const CullData r4 = cull_data(bvh, RayMaskMode::lut, 4);
  const RenderResult off = render_gpu(ctx(), scene, bvh, st, {}, &none);
  const RenderResult on = render_gpu(ctx(), scene, bvh, st, {}, &r4);
  print_counters("hair, no culling", off);
  print_counters("hair, R4 opt", on);
  ASSERT_EQ(off.counters[kPrimary].rays, 64u * 64u);
  EXPECT_GT(off.counters[kPrimary].tri_hits, 0u);
  EXPECT_GT(off.counters[kSecondary].rays, 0u);
  expect_culling_keeps_the_image("hair_r4", off, on, st.spp);
  if (on_lavapipe()) expect_same_render("hair, CPU renderer", on, render_cpu(scene, bvh, st, {}, &r4));
}

TEST_F(RenderGpuTest, BatchSizeAndRepeatsDoNotChangeTheImage) {
  RenderSettings st = small_settings(72, 40, 2, 4);
  GpuRenderer renderer(ctx(), default_scene(), default_bvh());
  const RenderResult whole = renderer.render(st);
  st.max_paths = 777;  // 4 batches per sample, the last one partial
  const RenderResult batched = renderer.render(st);
  EXPECT_EQ(whole.batches, 2u);
  EXPECT_EQ(batched.batches, 8u);
  EXPECT_EQ(batched.paths_in_flight, 777u);
  EXPECT_TRUE(test::bit_identical(whole.image, batched.image));
  EXPECT_EQ(whole.cost, batched.cost);
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) EXPECT_EQ(whole.counters[k], batched.counters[k]);
  // Unmapped buffers and staged copies (the discrete-GPU path).
  GpuRenderOptions staged_options;
  staged_options.force_staging = true;
  GpuRenderer staged(ctx(), default_scene(), default_bvh(), nullptr, staged_options);
  const RenderResult staged_result = staged.render(st);
  EXPECT_TRUE(test::bit_identical(whole.image, staged_result.image));
  EXPECT_EQ(whole.counters[kShadow], staged_result.counters[kShadow]);
  EXPECT_EQ(whole.queue_lengths, staged_result.queue_lengths);
  st.seed = 6;
  const RenderResult other_seed = renderer.render(st);
  EXPECT_FALSE(test::bit_identical(whole.image, other_seed.image));
}

// The portable kernels (no doubles, 32-bit counter pairs) and per-invocation counter
// atomics: culling still keeps the image bit for bit, and the image agrees with the
// fast kernels' (the portable edge fallback may move a hit by an ulp).
TEST_F(RenderGpuTest, PortableKernelsWithoutSubgroupReduction) {
  const RenderSettings st = small_settings(64, 36, 1, 3);
  GpuRenderOptions o;
  o.variant = gpu::KernelVariant::portable;
  o.subgroup_reduce = false;
  const CullData r4 = cull_data(default_bvh(), RayMaskMode::lut, 4);
  GpuRenderer off(ctx(), default_scene(), default_bvh(), nullptr, o);
  GpuRenderer on(ctx(), default_scene(), default_bvh(), &r4, o);
  EXPECT_FALSE(off.fast_variant());
  EXPECT_EQ(on.cull_mode(), gpu::SC_CULL_LUT);
  const RenderResult a = off.render(st), b = on.render(st);
  expect_culling_keeps_the_image("portable", a, b, st.spp);
  const RenderResult fast = render_gpu(ctx(), default_scene(), default_bvh(), st);
  const test::ChannelStats sa = test::channel_stats(a.image), sf = test::channel_stats(fast.image);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sa.mean[k], sf.mean[k], 1e-3 * sf.mean[k]);
  EXPECT_EQ(a.counters[kPrimary].rays, fast.counters[kPrimary].rays);
}

TEST_F(RenderGpuTest, ReportsStagesQueuesAndMemory) {
  const RenderSettings st = small_settings(40, 30, 1, 3);
  const RenderResult r = render_gpu(ctx(), default_scene(), default_bvh(), st);
  ASSERT_EQ(r.stages.size(), 7u);
  for (const StageTime& s : r.stages) {
    EXPECT_GE(s.seconds, 0.0) << s.name;
    EXPECT_GT(s.dispatches, 0u) << s.name;
  }
  EXPECT_GT(r.rays_per_second(kPrimary), 0.0);
  EXPECT_GT(r.rays_per_second(kShadow), 0.0);
  ASSERT_EQ(r.queue_lengths.size(), 4u);
  EXPECT_EQ(r.queue_lengths[0][gpu::SC_WF_QUEUE_RAY], 40u * 30u);
  for (std::uint32_t k = 0; k < r.queue_lengths.size(); ++k) {
    const auto& q = r.queue_lengths[k];
    EXPECT_EQ(q[gpu::SC_WF_QUEUE_MISS] + q[gpu::SC_WF_QUEUE_HIT], q[gpu::SC_WF_QUEUE_RAY]) << "bounce " << k;
    EXPECT_LE(q[gpu::SC_WF_QUEUE_SHADOW], q[gpu::SC_WF_QUEUE_HIT]) << "bounce " << k;
    if (k + 1 < r.queue_lengths.size()) {
      EXPECT_LE(r.queue_lengths[k + 1][gpu::SC_WF_QUEUE_RAY], q[gpu::SC_WF_QUEUE_HIT]) << "bounce " << k;
    }
  }
  std::uint64_t traced = 0, shadow = 0;
  for (const auto& q : r.queue_lengths) traced += q[gpu::SC_WF_QUEUE_RAY], shadow += q[gpu::SC_WF_QUEUE_SHADOW];
  EXPECT_EQ(traced, r.counters[kPrimary].rays + r.counters[kSecondary].rays);
  EXPECT_EQ(shadow, r.counters[kShadow].rays);
  EXPECT_EQ(r.queue_lengths.back()[gpu::SC_WF_QUEUE_SHADOW], 0u) << "no NEE at the last vertex";
  EXPECT_GT(r.device_bytes, default_bvh().stats.bytes);
  EXPECT_EQ(r.device, ctx().device_info().name);
}

// Shading reads a hit's vertices and material from the BVH's triangles: the renderer
// adds 8 bytes per scene triangle (its place in the BVH and its light) to the BVH's
// device data, not a second copy of the triangles.
TEST_F(RenderGpuTest, SceneDataIsTheBvhPlusEightBytesPerTriangle) {
  const Scene& scene = default_scene();
  const GpuRenderer renderer(ctx(), scene, default_bvh());
  const gpu::DeviceBvh bvh(ctx(), default_bvh(), nullptr);
  const std::uint64_t materials = shading_materials(scene).size() * sizeof(gpu::GpuMaterial);
  const std::uint64_t lights = build_light_table(scene).lights.size() * sizeof(gpu::EmissiveTriangle);
  ASSERT_GT(lights, 0u) << "the default scene has emissive triangles";
  EXPECT_EQ(renderer.scene_bytes(), bvh.bytes() + 8u * scene.triangle_count() + materials + lights);
}

TEST_F(RenderGpuTest, RejectsBadSettings) {
  GpuRenderer renderer(ctx(), default_scene(), default_bvh());
  RenderSettings st = small_settings(8, 8, 1, 65);
  EXPECT_THROW(renderer.render(st), InputError);
  st.max_depth = 2;
  st.spp = 0;
  EXPECT_THROW(renderer.render(st), InputError);
}

// An image larger than one buffer of the device is an error that names the size
// (checked before anything is allocated); sizes stay within --size's 16384.
TEST_F(RenderGpuTest, AnImageBeyondTheDevicesBufferLimitNamesTheSize) {
  const VkDeviceSize limit = gpu::Buffer::max_bytes(ctx());
  const std::uint64_t pixels = limit / sizeof(glm::vec4) + 1;
  const auto height = static_cast<std::uint32_t>((pixels + 16383) / 16384);
  if (limit == 0 || height > 16384) GTEST_SKIP() << "this device holds a 16384x16384 image in one buffer";
  GpuRenderer renderer(ctx(), default_scene(), default_bvh());
  RenderSettings st = small_settings(16384, height, 1, 1);
  try {
    renderer.render(st);
    ADD_FAILURE() << "a 16384x" << height << " image was accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("image too large for the device: 16384x" + std::to_string(height)), std::string::npos) << m;
    EXPECT_NE(m.find("smaller --size"), std::string::npos) << m;
  }
}

// The camera ray of test::box_maze_scene() needs more loop steps than lavapipe runs
// (gpu_tracer_test.cpp checks the count): the render says so instead of writing an
// image with that path unfinished.
TEST_F(RenderGpuTest, APathLongerThanTheDriversLoopLimitIsAnError) {
  const Scene s = test::box_maze_scene(80000);
  const WideBvh bvh = build_wide_bvh(s);
  RenderSettings st = small_settings(1, 1, 1, 0);
  st.camera = Camera{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 1.0f}, {0.0f, 1.0f, 0.0f}, 1e-4f};  // along the maze
  if (on_lavapipe()) {
    try {
      render_gpu(ctx(), s, bvh, st);
      FAIL() << "no error";
    } catch (const RuntimeError& e) {
      EXPECT_NE(std::string(e.what()).find("65535 iterations"), std::string::npos) << e.what();
    }
  } else {
    const RenderResult r = render_gpu(ctx(), s, bvh, st);
    EXPECT_GT(r.counters[kPrimary].tri_hits, 0u);  // the triangle behind the maze
  }
}

// ---- Analytic scenes, on both renderers ------------------------------------------

// A white furnace: a convex Lambertian sphere of albedo 1 under a uniform environment
// L. A ray leaving a convex surface never meets it again, so every path is camera ->
// (sphere ->) environment with throughput exactly 1: every pixel is L, with no noise.
// Expected: L per channel, within float rounding (1e-5 relative).
Scene furnace_scene(float metallic, float roughness) {
  Scene s;
  s.source = "furnace";
  Material m;
  m.base_color = glm::vec3(1.0f);
  m.metallic = metallic;
  m.roughness = roughness;
  s.materials = {m};
  test::add_sphere(s, glm::vec3(0.0f), 1.0f, 0);
  s.environment = {0.25f, 0.5f, 1.0f};
  s.camera = test::look_at({0.3f, 0.4f, 3.5f}, glm::vec3(0.0f), 0.75f);
  return s;
}

// Pixels whose camera ray (through the pixel centre, shrunk by a margin) hits the sphere.
std::vector<bool> sphere_pixels(const Scene& s, std::uint32_t w, std::uint32_t h) {
  const CameraFrame frame(*s.camera, w, h);
  std::vector<bool> use(std::size_t(w) * h, false);
  for (std::uint32_t y = 0; y < h; ++y)
    for (std::uint32_t x = 0; x < w; ++x) {
      bool all = true;
      for (float dx : {0.0f, 1.0f})
        for (float dy : {0.0f, 1.0f}) {
          const gpu::Ray r = frame.ray(float(x) + dx, float(y) + dy, w, h);
          const float b = glm::dot(r.origin, r.dir), c = glm::dot(r.origin, r.origin) - 0.95f * 0.95f;
          all = all && b * b - c > 0.0f;
        }
      use[std::size_t(y) * w + x] = all;
    }
  return use;
}

void expect_white_furnace(const char* who, const RenderResult& r, const Scene& s) {
  std::size_t off = 0;
  for (const glm::vec4& p : r.image.pixels)
    for (int c = 0; c < 3; ++c)
      if (std::abs(p[c] - s.environment[c]) > 1e-5f * s.environment[c]) ++off;
  EXPECT_EQ(off, 0u) << who << ": pixels differ from the environment radiance";
  EXPECT_GT(r.counters[kSecondary].rays, r.counters[kPrimary].rays / 4) << who << ": the sphere is hardly seen";
  EXPECT_EQ(r.counters[kShadow].rays, 0u) << who << ": no lights, no shadow rays";
}

TEST_F(RenderGpuTest, WhiteFurnaceConvexLambertianSphereIsTheEnvironment) {
  const Scene s = furnace_scene(0.0f, 1.0f);
  const WideBvh bvh = build_wide_bvh(s);
  const RenderSettings st = small_settings(48, 32, 2, 8);
  expect_white_furnace("GPU", render_gpu(ctx(), s, bvh, st), s);
  expect_white_furnace("CPU", render_cpu(s, bvh, st), s);
}

// A closed box, all six walls Lambertian with albedo a and emission Le (both sides),
// seen from inside: every path stays in the box, and with at most D bounces the
// radiance is exactly L = Le * (1 + a + ... + a^D) everywhere. Next-event estimation,
// MIS and Russian roulette are all at work (every wall is a light); the estimate is
// unbiased, so the image mean must be L within 5 standard errors, the standard error
// being the pixels' standard deviation / sqrt(pixels) (each pixel an independent
// mean of spp samples). With D = 0 the camera sees the walls' emission exactly.
Scene emissive_box(float albedo, float emission) {
  Scene s;
  s.source = "emissive box";
  Material m;
  m.base_color = glm::vec3(albedo);
  m.emission = glm::vec3(emission);
  s.materials = {m};
  test::add_box(s, 1.0f, 0);
  s.environment = glm::vec3(0.0f);
  s.camera = test::look_at({0.1f, 0.2f, 0.3f}, {1.0f, 0.5f, -0.4f}, 1.3f);
  return s;
}

void expect_box_radiance(const char* who, const RenderResult& r, double expected) {
  const test::ChannelStats st = test::channel_stats(r.image);
  for (int c = 0; c < 3; ++c) {
    const double standard_error = st.stddev[c] / std::sqrt(double(st.count));
    std::printf("  %s: channel %d mean %.5f, expected %.5f, standard error %.5f\n", who, c, st.mean[c], expected,
                standard_error);
    EXPECT_GT(st.stddev[c], 0.0) << who;
    EXPECT_NEAR(st.mean[c], expected, 5.0 * standard_error + 1e-6) << who << " channel " << c;
  }
}

TEST_F(RenderGpuTest, EmissiveBoxMatchesTheGeometricSeriesOnBothRenderers) {
  const float albedo = 0.5f, emission = 1.0f;
  const Scene s = emissive_box(albedo, emission);
  const WideBvh bvh = build_wide_bvh(s);

  RenderSettings st = small_settings(64, 48, 2, 0);
  const RenderResult direct = render_gpu(ctx(), s, bvh, st);
  for (const glm::vec4& p : direct.image.pixels) ASSERT_EQ(glm::vec3(p), glm::vec3(emission));

  st.max_depth = 5;
  double expected = 0.0;
  for (std::uint32_t j = 0; j <= st.max_depth; ++j) expected += emission * std::pow(double(albedo), double(j));
  const RenderResult g = render_gpu(ctx(), s, bvh, st);
  expect_box_radiance("GPU", g, expected);
  for (std::size_t k = 0; k < g.queue_lengths.size(); ++k)
    EXPECT_EQ(g.queue_lengths[k][gpu::SC_WF_QUEUE_MISS], 0u) << "a ray left the closed box at bounce " << k;
  EXPECT_GT(g.counters[kShadow].rays, g.counters[kPrimary].rays / 2) << "next-event estimation barely ran";
  const RenderResult c = render_cpu(s, bvh, st);
  expect_box_radiance("CPU", c, expected);
}

// A glossy metal sphere (metallic 1, F0 = 1, roughness 0.3) in the furnace: single-
// scattering GGX keeps almost all energy at this roughness (it loses a few percent at
// grazing angles), so the sphere's mean lies within [0.9, 1] * L up to noise; and the
// GPU and the CPU render agree.
TEST_F(RenderGpuTest, GlossyMetalSphereInTheFurnace) {
  const Scene s = furnace_scene(1.0f, 0.3f);
  const WideBvh bvh = build_wide_bvh(s);
  const RenderSettings st = small_settings(64, 48, 2, 8);
  const std::vector<bool> use = sphere_pixels(s, st.width, st.height);
  const RenderResult g = render_gpu(ctx(), s, bvh, st);
  const RenderResult c = render_cpu(s, bvh, st);
  const test::ChannelStats sg = test::channel_stats(g.image, use), sc = test::channel_stats(c.image, use);
  ASSERT_GT(sg.count, 200u);
  for (int k = 0; k < 3; ++k) {
    const double L = s.environment[k], se = sg.stddev[k] / std::sqrt(double(sg.count));
    std::printf("  metal sphere channel %d: GPU %.5f, CPU %.5f (L %.3f, standard error %.5f)\n", k, sg.mean[k],
                sc.mean[k], L, se);
    EXPECT_GT(sg.mean[k], 0.9 * L);
    EXPECT_LT(sg.mean[k], L + 5.0 * se);
    EXPECT_NEAR(sg.mean[k], sc.mean[k], 5.0 * se * std::sqrt(2.0) + 1e-6);
  }
}

// The two renderers run the same integrator (shaders/shared/path_shading.h) with the
// same random numbers. On lavapipe, whose float operations round as the host's do
// (IEEE, no fused multiply-add; path_shading.h spells out what a driver might do
// otherwise: sin and cos, the order of a dot product's sums, the inexact rewrites that
// `precise` forbids), the images are the same bit for bit, with the same counters and
// cost buffers. Elsewhere (a GPU's division and square root may round differently) the
// means agree within the noise (5 standard errors of the difference of two
// independent images: a bound, the images being nearly the same).
TEST_F(RenderGpuTest, DefaultSceneGpuAgreesWithCpu) {
  const RenderSettings st = small_settings(80, 45, 2, 4);
  const RenderResult g = render_gpu(ctx(), default_scene(), default_bvh(), st);
  const RenderResult c = render_cpu(default_scene(), default_bvh(), st);
  expect_cost_adds_up_to_the_counters("gpu", g, st.spp);
  expect_cost_adds_up_to_the_counters("cpu", c, st.spp);
  EXPECT_GT(g.counters[kShadow].rays, 0u);
  EXPECT_GT(g.counters[kSecondary].rays, 0u);
  if (on_lavapipe()) {
    expect_same_render("default scene", g, c);
    return;
  }
  const test::ChannelStats sg = test::channel_stats(g.image), sc = test::channel_stats(c.image);
  for (int k = 0; k < 3; ++k) {
    const double se = std::sqrt((sg.stddev[k] * sg.stddev[k] + sc.stddev[k] * sc.stddev[k]) / double(sg.count));
    std::printf("  channel %d: GPU %.5f CPU %.5f (standard error %.5f)\n", k, sg.mean[k], sc.mean[k], se);
    EXPECT_NEAR(sg.mean[k], sc.mean[k], 5.0 * se);
  }
  for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
    const double a = double(g.counters[k].rays), b = double(c.counters[k].rays);
    EXPECT_NEAR(a, b, 0.01 * b) << "ray kind " << k;
  }
  EXPECT_EQ(g.counters[kPrimary].rays, c.counters[kPrimary].rays);
}

// The culled twins, in whole renders: the GPU's culling kernel (LUT, codebook,
// triangle masks) and the CPU's RayCuller give the same image, and cull the same
// children, on lavapipe bit for bit; and the glossy metal path (GGX sampling and
// evaluation) is the same on both.
TEST_F(RenderGpuTest, CulledAndGlossyRendersAreTheSameOnGpuAndCpu) {
  if (!on_lavapipe()) GTEST_SKIP() << "bit-for-bit agreement is asserted on lavapipe only";
  const RenderSettings st = small_settings(64, 36, 2, 4);
  for (const bool triangle_masks : {false, true}) {
    const CullData cull = cull_data(default_bvh(), RayMaskMode::lut, 4, CodebookKind::optimized, true, triangle_masks);
    const RenderResult g = render_gpu(ctx(), default_scene(), default_bvh(), st, {}, &cull);
    const RenderResult c = render_cpu(default_scene(), default_bvh(), st, {}, &cull);
    EXPECT_GT(g.counters[kSecondary].children_culled, 0u);
    expect_same_render(triangle_masks ? "culled, triangle masks" : "culled", g, c);
  }
  const Scene metal = furnace_scene(1.0f, 0.3f);
  const WideBvh bvh = build_wide_bvh(metal);
  expect_same_render("metal sphere", render_gpu(ctx(), metal, bvh, st), render_cpu(metal, bvh, st));
}

}  // namespace
}  // namespace subcull
