// gpu_tracer_test.cpp: the GPU traversal against the C++ reference: the same closest
// hits (triangle, t, u, v), occlusion and counters, with culling off and by LUT
// (R = 4 and 6, optimized codebook), on the default scene and the shared scenes.
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "bvh/test_scenes.h"
#include "gpu/device_bvh.h"
#include "gpu_test_support.h"

namespace subcull {
namespace {

using test::cpu_trace;
using test::CpuResult;
using test::gpu_trace;
using test::GpuTest;
using test::TestScene;

constexpr std::uint32_t kRays = 20000;

struct RaySet {
  const char* name;
  std::vector<gpu::Ray> rays;
};

std::vector<RaySet> ray_sets(const TestScene& ts, std::uint32_t seed) {
  std::vector<RaySet> sets;
  sets.push_back({"random", test::random_rays(ts.scene, kRays, seed)});
  sets.push_back({"camera", test::camera_rays(ts.scene, kRays, seed + 1)});
  return sets;
}

// Same triangle for every ray, t within 1e-6 relative; bit-exact is what the kernel
// is built for (and is required where `bit_exact` says so).
void expect_hits_match(const std::string& what, std::span<const gpu::Hit> cpu, std::span<const gpu::Hit> gpu,
                       std::span<const gpu::Ray> rays, bool bit_exact) {
  const test::HitComparison c = test::compare_hits(cpu, gpu, rays);
  std::printf("  %-28s %zu rays, %zu hits, %zu bit-exact, %zu other triangle, max t rel error %.3g\n", what.c_str(),
              c.rays, c.hits, c.bit_exact, c.prim_mismatches, c.max_t_rel_error);
  EXPECT_EQ(c.prim_mismatches, 0u) << what << ": " << c.first_mismatch;
  EXPECT_LE(c.max_t_rel_error, 1e-6) << what;
  if (bit_exact) {
    EXPECT_EQ(c.bit_exact, c.rays) << what;
  }
  EXPECT_GT(c.hits, c.rays / 20) << what << ": too few hits to mean much";
}

void expect_occlusion_match(const std::string& what, std::span<const gpu::Hit> cpu, std::span<const gpu::Hit> gpu) {
  std::size_t differ = 0, occluded = 0;
  for (std::size_t i = 0; i < cpu.size(); ++i) {
    const bool c = cpu[i].prim != gpu::SC_NO_HIT, g = gpu[i].prim != gpu::SC_NO_HIT;
    differ += c != g;
    occluded += c;
  }
  std::printf("  %-28s %zu rays, %zu occluded, %zu differ\n", what.c_str(), cpu.size(), occluded, differ);
  EXPECT_EQ(differ, 0u) << what;
}

class GpuTrace : public GpuTest {};

TEST_F(GpuTrace, DefaultSceneClosestHitsAndCountersMatchCpu) {
  TestScene& ts = test::default_scene();
  gpu::GpuTracer tracer(ctx(), ts.bvh);
  EXPECT_EQ(tracer.cull_mode(), gpu::SC_CULL_NONE);
  for (const RaySet& set : ray_sets(ts, 11)) {
    const CpuResult cpu = cpu_trace(ts.bvh, nullptr, set.rays);
    TraceCounters counters;
    const std::vector<gpu::Hit> hits = gpu_trace(tracer, set.rays, counters);
    expect_hits_match(std::string("default/none/") + set.name, cpu.hits, hits, set.rays, on_lavapipe());
    EXPECT_EQ(counters, cpu.counters) << set.name;
    EXPECT_EQ(counters.children_culled, 0u);
  }
}

TEST_F(GpuTrace, DefaultSceneAnyHitMatchesCpu) {
  TestScene& ts = test::default_scene();
  gpu::GpuTracer tracer(ctx(), ts.bvh);
  for (const RaySet& set : ray_sets(ts, 21)) {
    const CpuResult cpu = cpu_trace(ts.bvh, nullptr, set.rays, true);
    TraceCounters counters;
    const std::vector<gpu::Hit> hits = gpu_trace(tracer, set.rays, counters, true);
    expect_occlusion_match(std::string("default/none/any/") + set.name, cpu.hits, hits);
    EXPECT_EQ(counters, cpu.counters) << set.name;
  }
}

// R, and codebook (true) or raw masks.
class GpuTraceCulling : public GpuTest, public ::testing::WithParamInterface<std::tuple<int, bool>> {};

// Culling on: hits equal the unculled reference (culling is conservative), counters
// equal the CPU's filtered traversal, and children really are culled.
TEST_P(GpuTraceCulling, DefaultSceneMatchesCpu) {
  TestScene& ts = test::default_scene();
  const auto [res, compressed] = GetParam();
  const CullData& cull = ts.cull(res, compressed);
  gpu::GpuTracer tracer(ctx(), ts.bvh, &cull);
  EXPECT_EQ(tracer.cull_mode(), compressed ? gpu::SC_CULL_LUT : gpu::SC_CULL_LUT_RAW);
  for (const RaySet& set : ray_sets(ts, 31)) {
    const std::string what = "default/" + cull.config.name() + "/" + set.name;
    const CpuResult plain = cpu_trace(ts.bvh, nullptr, set.rays);
    const CpuResult cpu = cpu_trace(ts.bvh, &cull, set.rays);
    TraceCounters counters;
    const std::vector<gpu::Hit> hits = gpu_trace(tracer, set.rays, counters);
    expect_hits_match(what, cpu.hits, hits, set.rays, on_lavapipe());
    expect_hits_match(what + " vs off", plain.hits, hits, set.rays, on_lavapipe());
    EXPECT_EQ(counters, cpu.counters) << what;
    EXPECT_GT(counters.children_culled, 0u) << what;
    EXPECT_LT(counters.intersections(), plain.counters.intersections()) << what;
  }
  // The mask and table bytes that stats and render report are what the device holds:
  // R^3 bits in whole 64-bit words per pattern, mask or row (8 bytes at R = 4, 32 at 6).
  const std::size_t row = std::size_t(res * res * res + 63) / 64 * 8;
  const std::size_t patterns = compressed ? std::size_t(kMaskContexts) * kCodebookSize : ts.bvh.children.size();
  const gpu::DeviceBvh device(ctx(), ts.bvh, &cull);
  EXPECT_EQ(device.mask_bytes(), patterns * row);
  EXPECT_EQ(cull.mask_bytes(), device.mask_bytes() + (compressed ? ts.bvh.children.size() : 0));
  EXPECT_EQ(device.lut_bytes(), (cull.lut.face_face.size() + cull.lut.inner_face.size()) * row);
  EXPECT_EQ(cull.lut_bytes(), device.lut_bytes());
  // Any hit with culling.
  const std::vector<gpu::Ray> rays = test::random_rays(ts.scene, kRays, 41);
  const CpuResult cpu = cpu_trace(ts.bvh, &cull, rays, true);
  TraceCounters counters;
  const std::vector<gpu::Hit> hits = gpu_trace(tracer, rays, counters, true);
  expect_occlusion_match("default/" + cull.config.name() + "/any", cpu.hits, hits);
  EXPECT_EQ(counters, cpu.counters);
}

// The paper's R = 4 and 6, and every other resolution the options take (2..6).
INSTANTIATE_TEST_SUITE_P(Res, GpuTraceCulling, ::testing::Combine(::testing::Values(2, 3, 4, 5, 6), ::testing::Bool()),
                         [](const ::testing::TestParamInfo<std::tuple<int, bool>>& p) {
                           return "R" + std::to_string(std::get<0>(p.param)) + (std::get<1>(p.param) ? "Codebook" : "Raw");
                         });

// The triangle-mask extension on the device, with a codebook and with raw masks: the
// CPU's hits and counters (closest and any hit), the same box work as without triangle
// masks and fewer triangle tests, and the triangles' tables (or masks) after the
// children's.
class GpuTraceTriangleMasks : public GpuTest, public ::testing::WithParamInterface<std::tuple<int, bool>> {};

TEST_P(GpuTraceTriangleMasks, DefaultSceneMatchesCpu) {
  TestScene& ts = test::default_scene();
  const auto [res, compressed] = GetParam();
  const CullData& cull = ts.cull(res, compressed, true);
  const CullData& plain_cull = ts.cull(res, compressed, false);
  gpu::GpuTracer tracer(ctx(), ts.bvh, &cull);
  gpu::GpuTracer without(ctx(), ts.bvh, &plain_cull);
  for (const bool any : {false, true}) {
    for (const RaySet& set : ray_sets(ts, 51)) {
      const std::string what = "default/" + cull.config.name() + "/" + set.name + (any ? "/any" : "");
      const CpuResult plain = cpu_trace(ts.bvh, nullptr, set.rays, any);
      const CpuResult cpu = cpu_trace(ts.bvh, &cull, set.rays, any);
      TraceCounters counters, counters_without;
      const std::vector<gpu::Hit> hits = gpu_trace(tracer, set.rays, counters, any);
      (void)gpu_trace(without, set.rays, counters_without, any);
      if (any) {
        expect_occlusion_match(what, cpu.hits, hits);
        expect_occlusion_match(what + " vs off", plain.hits, hits);
      } else {
        expect_hits_match(what, cpu.hits, hits, set.rays, on_lavapipe());
        expect_hits_match(what + " vs off", plain.hits, hits, set.rays, on_lavapipe());
      }
      EXPECT_EQ(counters, cpu.counters) << what;
      EXPECT_EQ(counters.box_tests, counters_without.box_tests) << what;
      EXPECT_EQ(counters.children_culled, counters_without.children_culled) << what;
      if (!any) {
        EXPECT_EQ(counters.tri_hits, counters_without.tri_hits) << what;
      }
      EXPECT_LT(counters.tri_tests, counters_without.tri_tests) << what;
    }
  }
  const std::size_t row = res == 4 ? 8 : 32;
  const gpu::DeviceBvh device(ctx(), ts.bvh, &cull);
  if (compressed) {
    EXPECT_EQ(device.mask_bytes(), std::size_t(2 * kMaskContexts - kFirstLeafContext) * kCodebookSize * row);
    EXPECT_EQ(cull.mask_bytes() + cull.triangle_mask_bytes(),
              device.mask_bytes() + ts.bvh.children.size() + ts.bvh.triangles.size());
  } else {
    EXPECT_EQ(device.mask_bytes(), (ts.bvh.children.size() + ts.bvh.triangles.size()) * row);
    EXPECT_EQ(cull.mask_bytes() + cull.triangle_mask_bytes(), device.mask_bytes());
  }
}

INSTANTIATE_TEST_SUITE_P(Masks, GpuTraceTriangleMasks,
                         ::testing::Combine(::testing::Values(4, 6), ::testing::Values(true, false)),
                         [](const ::testing::TestParamInfo<std::tuple<int, bool>>& p) {
                           return "R" + std::to_string(std::get<0>(p.param)) + (std::get<1>(p.param) ? "" : "Raw");
                         });

// The kernel sorts a node's children with a sorting network sized by the BVH's width
// (a specialization constant): widths 2 and 8 visit nodes in the CPU's order too, with
// culling off and on.
TEST_F(GpuTrace, Width2And8MatchCpu) {
  for (const std::uint32_t width : {2u, 8u}) {
    TestScene ts;
    ProceduralOptions small;
    small.strands = 600;
    ts.scene = make_default_scene(small);
    BvhBuildOptions options;
    options.width = width;
    ts.bvh = build_wide_bvh(ts.scene, options);
    ASSERT_EQ(ts.bvh.width, width);
    const std::vector<gpu::Ray> rays = test::random_rays(ts.scene, 5000, 51);
    for (const CullData* cull : {static_cast<const CullData*>(nullptr), &ts.cull(4)}) {
      const std::string what = "width " + std::to_string(width) + (cull ? "/R4" : "/none");
      gpu::GpuTracer tracer(ctx(), ts.bvh, cull);
      const CpuResult cpu = cpu_trace(ts.bvh, cull, rays);
      TraceCounters counters;
      const std::vector<gpu::Hit> hits = gpu_trace(tracer, rays, counters);
      expect_hits_match(what, cpu.hits, hits, rays, on_lavapipe());
      EXPECT_EQ(counters, cpu.counters) << what;
      const CpuResult cpu_any = cpu_trace(ts.bvh, cull, rays, true);
      TraceCounters any_counters;
      const std::vector<gpu::Hit> any_hits = gpu_trace(tracer, rays, any_counters, true);
      expect_occlusion_match(what + "/any", cpu_any.hits, any_hits);
      EXPECT_EQ(any_counters, cpu_any.counters) << what;
    }
  }
}

// The kernel for devices without doubles, 64-bit atomics and subgroup arithmetic:
// the same counters (32-bit pair atomics, one per invocation), the same triangles.
// Its float edge fallback (exact products by Dekker's method) decides the sign of an
// edge function exactly like the double one but can differ from it in the last bit
// (double rounding), so on-edge hits may differ in the last bits of t, u, v: not
// required bit-exact, t within 1e-6 relative.
TEST_F(GpuTrace, PortableKernelMatchesCpu) {
  TestScene& ts = test::default_scene();
  const CullData& cull = ts.cull(4);
  gpu::GpuTracerOptions o;
  o.variant = gpu::KernelVariant::portable;
  o.subgroup_reduce = false;
  for (const CullData* c : {static_cast<const CullData*>(nullptr), &cull}) {
    gpu::GpuTracer tracer(ctx(), ts.bvh, c, o);
    EXPECT_FALSE(tracer.fast_variant());
    const std::vector<gpu::Ray> rays = test::random_rays(ts.scene, kRays, 51);
    const CpuResult cpu = cpu_trace(ts.bvh, c, rays);
    TraceCounters counters;
    const std::vector<gpu::Hit> hits = gpu_trace(tracer, rays, counters);
    expect_hits_match(std::string("default/portable/") + (c ? "lut" : "none"), cpu.hits, hits, rays, false);
    EXPECT_EQ(counters, cpu.counters);
  }
}

// The discrete-GPU path (staging copies), several dispatches per trace() and a 2D
// grid of workgroups; counters land in the slot of their ray kind.
TEST_F(GpuTrace, StagingChunksAnd2DGrid) {
  TestScene& ts = test::default_scene();
  const CullData& cull = ts.cull(4);
  gpu::GpuTracerOptions o;
  o.force_staging = true;
  o.chunk_rays = 7000;
  o.max_groups_x = 5;
  gpu::GpuTracer tracer(ctx(), ts.bvh, &cull, o);
  const std::vector<gpu::Ray> rays = test::random_rays(ts.scene, kRays, 61);
  const CpuResult cpu = cpu_trace(ts.bvh, &cull, rays);
  for (std::uint32_t kind : {gpu::SC_RAY_KIND_SECONDARY, gpu::SC_RAY_KIND_SHADOW}) {
    std::vector<gpu::Hit> hits(rays.size());
    std::vector<std::uint32_t> cost(rays.size());
    TraceCounters counters;
    tracer.trace(rays, hits, counters, false, kind, cost);
    expect_hits_match("default/staged/lut", cpu.hits, hits, rays, on_lavapipe());
    EXPECT_EQ(counters, cpu.counters);
    const std::uint64_t total = std::accumulate(cost.begin(), cost.end(), std::uint64_t(0));
    EXPECT_EQ(total, counters.intersections());
  }
}

TEST_F(GpuTrace, CostIsBoxPlusTriangleTestsPerRay) {
  TestScene& ts = test::default_scene();
  gpu::GpuTracer tracer(ctx(), ts.bvh);
  const std::vector<gpu::Ray> rays = test::camera_rays(ts.scene, 4000, 71);
  std::vector<gpu::Hit> hits(rays.size());
  std::vector<std::uint32_t> cost(rays.size());
  TraceCounters counters;
  tracer.trace(rays, hits, counters, false, gpu::SC_RAY_KIND_PRIMARY, cost);
  for (std::size_t i = 0; i < rays.size(); i += 97) {
    TraceCounters one;
    closest_hit(ts.bvh, rays[i], one);
    EXPECT_EQ(cost[i], one.intersections()) << i;
  }
  EXPECT_GT(tracer.last_gpu_seconds(), 0.0);
}

TEST_F(GpuTrace, RejectsCullDataItCannotUse) {
  TestScene& ts = test::default_scene();
  CullData dda;
  dda.config.ray_mask = RayMaskMode::dda;
  EXPECT_THROW(gpu::GpuTracer(ctx(), ts.bvh, &dda), InputError);
  CullData raw;  // raw masks, but none built
  raw.config.compressed = false;
  EXPECT_THROW(gpu::GpuTracer(ctx(), ts.bvh, &raw), InputError);
  CullData empty;  // lut, compressed, but no tables
  EXPECT_THROW(gpu::GpuTracer(ctx(), ts.bvh, &empty), InputError);
  CullData raw_triangles = ts.cull(4, false);  // raw triangle masks asked for, none built
  raw_triangles.config.triangle_masks = true;
  EXPECT_THROW(gpu::GpuTracer(ctx(), ts.bvh, &raw_triangles), InputError);
  CullData no_triangle_codes = ts.cull(4);  // triangle masks asked for, none built
  no_triangle_codes.config.triangle_masks = true;
  EXPECT_THROW(gpu::GpuTracer(ctx(), ts.bvh, &no_triangle_codes), InputError);
  CullData none;
  none.config.ray_mask = RayMaskMode::none;
  gpu::GpuTracer off(ctx(), ts.bvh, &none);
  EXPECT_EQ(off.cull_mode(), gpu::SC_CULL_NONE);
}

// lavapipe ends a shader's loops after 65535 iterations, silently: the kernel must
// notice and the tracer must say so, never hand back the unfinished ray's hit.
TEST_F(GpuTrace, ARayLongerThanTheDriversLoopLimitIsAnErrorNotAWrongHit) {
  const Scene scene = test::box_maze_scene(80000);
  const WideBvh bvh = build_wide_bvh(scene);
  const std::vector<gpu::Ray> rays = {{{0.0f, 0.0f, 0.0f}, 0.0f, {0.0f, 0.0f, 1.0f}, std::numeric_limits<float>::infinity()}};
  const CpuResult cpu = cpu_trace(bvh, nullptr, rays);
  ASSERT_EQ(cpu.hits[0].prim, 80000u);  // the triangle behind the maze
  // Every node, leaf and triangle test is one loop iteration on the device at least.
  ASSERT_GT(cpu.counters.nodes_visited + cpu.counters.tri_tests, 65535u);

  gpu::GpuTracer tracer(ctx(), bvh);
  std::vector<gpu::Hit> hits(rays.size());
  TraceCounters counters;
  if (on_lavapipe()) {
    try {
      tracer.trace(rays, hits, counters);
      FAIL() << "no error; hit prim " << hits[0].prim;
    } catch (const RuntimeError& e) {
      EXPECT_NE(std::string(e.what()).find("65535 iterations"), std::string::npos) << e.what();
    }
  } else {
    tracer.trace(rays, hits, counters);  // no such limit: the CPU's hit
    EXPECT_EQ(hits[0].prim, cpu.hits[0].prim);
    EXPECT_EQ(counters, cpu.counters);
  }
}

// Every box of a plane is flat on an axis (as half the leaves of architecture are):
// such a box is culled in its grown mask grid (mask_grid_box()), which the kernel
// grows with the same floats as the C++, so it culls the same children and no hit.
TEST_F(GpuTrace, FlatBoxesCullLikeTheCpu) {
  TestScene ts;
  ts.scene = test::flat_grid(64, 7);
  ts.bvh = build_wide_bvh(ts.scene);
  for (int res : {4, 6}) {
    const CullData& cull = ts.cull(res);
    gpu::GpuTracer tracer(ctx(), ts.bvh, &cull);
    const std::vector<gpu::Ray> rays = test::random_rays(ts.scene, kRays, 51);
    const CpuResult plain = cpu_trace(ts.bvh, nullptr, rays);
    const CpuResult cpu = cpu_trace(ts.bvh, &cull, rays);
    TraceCounters counters;
    const std::vector<gpu::Hit> hits = gpu_trace(tracer, rays, counters);
    const std::string what = "plane/" + cull.config.name();
    expect_hits_match(what, cpu.hits, hits, rays, on_lavapipe());
    expect_hits_match(what + " vs off", plain.hits, hits, rays, on_lavapipe());
    EXPECT_EQ(counters, cpu.counters) << what;
    EXPECT_GT(counters.children_culled, 0u) << what;
    EXPECT_LT(counters.intersections(), plain.counters.intersections()) << what;
  }
}

// ---- Shared scenes ---------------------------------------------------------------

class GpuSharedScene : public GpuTest {
 protected:
  // Every ray set of the scene, culling off and on: GPU hits and counters equal the
  // CPU's; returns the intersections off and on, summed over the sets.
  std::pair<std::uint64_t, std::uint64_t> check(const std::string& name, TestScene& ts, const CullData& cull,
                                                std::uint32_t seed) {
    gpu::GpuTracer off(ctx(), ts.bvh);
    gpu::GpuTracer on(ctx(), ts.bvh, &cull);
    std::uint64_t total_off = 0, total_on = 0;
    for (const RaySet& set : ray_sets(ts, seed)) {
      const std::string what = name + "/" + set.name;
      const CpuResult cpu_off = cpu_trace(ts.bvh, nullptr, set.rays);
      const CpuResult cpu_on = cpu_trace(ts.bvh, &cull, set.rays);
      TraceCounters c_off, c_on;
      const std::vector<gpu::Hit> h_off = gpu_trace(off, set.rays, c_off);
      const std::vector<gpu::Hit> h_on = gpu_trace(on, set.rays, c_on);
      expect_hits_match(what + "/none", cpu_off.hits, h_off, set.rays, on_lavapipe());
      expect_hits_match(what + "/" + cull.config.name(), cpu_on.hits, h_on, set.rays, on_lavapipe());
      expect_hits_match(what + "/lut vs none", h_off, h_on, set.rays, true);  // culling is invisible
      EXPECT_EQ(c_off, cpu_off.counters) << what;
      EXPECT_EQ(c_on, cpu_on.counters) << what;
      std::printf("  %-28s intersections %llu -> %llu (%.3f), culled %llu\n", what.c_str(),
                  static_cast<unsigned long long>(c_off.intersections()),
                  static_cast<unsigned long long>(c_on.intersections()),
                  double(c_on.intersections()) / double(c_off.intersections()),
                  static_cast<unsigned long long>(c_on.children_culled));
      total_off += c_off.intersections();
      total_on += c_on.intersections();
    }
    return {total_off, total_on};
  }
};

TEST_F(GpuSharedScene, HairCullingMatchesCpuAndSavesIntersections) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_testhair1/testhair1_ribbons.glb");
  TestScene& ts = test::file_scene(path);
  const auto [off, on] = check("hair", ts, ts.cull(4), 81);
  EXPECT_LT(on, off);
  const auto [off_again, with_triangles] = check("hair", ts, ts.cull(4, true, true), 81);
  EXPECT_EQ(off_again, off);
  EXPECT_LT(with_triangles, on);
  // Raw masks with triangle masks: each mask a subset of its codebook pattern.
  const auto [off_raw, raw_with_triangles] = check("hair", ts, ts.cull(4, false, true), 81);
  EXPECT_EQ(off_raw, off);
  EXPECT_LE(raw_with_triangles, with_triangles);
}

// Half the crypt's leaves are flat boxes (walls, floors): culled in grown grids.
TEST_F(GpuSharedScene, CryptCullingMatchesCpuAndSavesIntersections) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb");
  TestScene& ts = test::file_scene(path);
  const auto [off, on] = check("crypt", ts, ts.cull(4), 85);
  EXPECT_LT(on, off);
}

TEST_F(GpuSharedScene, BunnyMatchesCpu) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "scan_stanford_bunny/stanford-bunny.obj");
  TestScene& ts = test::file_scene(path);
  check("bunny", ts, ts.cull(6), 91);
}

}  // namespace
}  // namespace subcull
