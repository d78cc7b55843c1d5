// cpu_tracer_test.cpp: the BVH traversal against brute force, its counters, its
// culling hook, and watertightness through shared edges and vertices.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bvh/bvh.h"
#include "bvh/test_scenes.h"
#include "random_rays.h"
#include "scene/scene.h"
#include "test_support.h"
#include "trace/cpu_tracer.h"
#include "trace/traversal.h"
#include "trace/triangle_test.h"

namespace subcull {
namespace {

using test::shared_scene_cached;

constexpr float kInf = std::numeric_limits<float>::infinity();

gpu::Ray make_ray(const glm::vec3& o, const glm::vec3& d, float tmin = 0.0f, float tmax = kInf) {
  return {o, tmin, d, tmax};
}

glm::vec3 vertex(const Scene& s, std::size_t tri, int k) { return s.positions[s.triangles[tri][k]]; }

// The oracle: the same triangle test over every scene triangle, in scene order.
gpu::Hit brute_force(const Scene& scene, const gpu::Ray& ray) {
  const WatertightRay w(ray.origin, ray.dir);
  gpu::Hit best{kInf, gpu::SC_NO_HIT, 0.0f, 0.0f};
  float tmax = ray.tmax;
  for (std::size_t i = 0; i < scene.triangles.size(); ++i) {
    float t, u, v;
    if (intersect_triangle(w, vertex(scene, i, 0), vertex(scene, i, 1), vertex(scene, i, 2), ray.tmin, tmax, t, u, v)) {
      tmax = t;
      best = {t, static_cast<std::uint32_t>(i), u, v};
    }
  }
  return best;
}

// Whether the triangle `prim` is hit by the ray exactly as `hit` says.
bool really_hit(const Scene& scene, const gpu::Ray& ray, const gpu::Hit& hit) {
  float t = 0, u = 0, v = 0;
  return hit.prim < scene.triangles.size() &&
         intersect_triangle(WatertightRay(ray.origin, ray.dir), vertex(scene, hit.prim, 0), vertex(scene, hit.prim, 1),
                            vertex(scene, hit.prim, 2), ray.tmin, ray.tmax, t, u, v) &&
         t == hit.t && u == hit.u && v == hit.v;
}

struct Comparison {
  std::string errors;       // the first few mismatches, "" if none
  std::uint32_t hits = 0;   // rays brute force finds a hit for
  std::uint32_t near_ties = 0;
};

// Compares closest and any hit with brute force for every ray. Several triangles may
// share the closest t (shared edges): then any of them will do, as long as it really
// is hit at that t.
//
// Near ties: the computed t of a triangle is off by its rounding error, which scales
// with the triangle's coordinates relative to the origin, not with t, so it can fall
// outside the (tight, conservatively tested) interval of its own box. The traversal
// then prunes that box against a second triangle hit a few ulps later (both lie on
// the same surface, e.g. a floor of big triangles), while brute force keeps the
// smaller t. No box-level padding bounds this error, so such a near tie is accepted:
// the reported triangle must really be hit at its t, which may exceed brute force's by
// at most 1e-5 of the scene's coordinate scale along the ray.
Comparison compare_with_brute_force(const Scene& scene, const WideBvh& bvh, const std::vector<gpu::Ray>& rays,
                                    const std::vector<gpu::Hit>& expected) {
  Comparison result;
  int failures = 0;
  TraceCounters counters;
  const Aabb b = scene.bounds();
  const float scale = std::max(glm::length(b.lo), glm::length(b.hi));
  auto report = [&](std::size_t i, const std::string& what) {
    if (++failures <= 5) result.errors += "ray " + std::to_string(i) + ": " + what + "\n";
  };
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const gpu::Ray& ray = rays[i];
    const gpu::Hit want = expected[i];
    const gpu::Hit got = closest_hit(bvh, ray, counters);
    const bool hit = want.prim != gpu::SC_NO_HIT;
    result.hits += hit ? 1 : 0;
    if (!hit) {
      if (got.prim != gpu::SC_NO_HIT || got.t != kInf) report(i, "brute force misses, closest hit does not");
    } else if (got.t == want.t) {
      if (got.prim == want.prim ? got.u != want.u || got.v != want.v : !really_hit(scene, ray, got))
        report(i, "prim " + std::to_string(got.prim) + " not hit as reported");
    } else {
      const float tolerance = 1e-5f * std::max(scale, glm::length(ray.origin)) / glm::length(ray.dir);
      const bool near_tie = got.t > want.t && got.t - want.t <= tolerance && really_hit(scene, ray, got);
      if (!near_tie)
        report(i, "t " + std::to_string(got.t) + " (prim " + std::to_string(got.prim) + "), brute force " +
                      std::to_string(want.t) + " (prim " + std::to_string(want.prim) + ")");
      result.near_ties += near_tie ? 1 : 0;
    }
    if (any_hit(bvh, ray, counters) != hit) report(i, "any hit disagrees");
    if (hit) {
      // Nothing lies strictly before brute force's closest hit.
      gpu::Ray shorter = ray;
      shorter.tmax = want.t;
      if (any_hit(bvh, shorter, counters)) report(i, "any hit before the closest hit");
      if (closest_hit(bvh, shorter, counters).prim != gpu::SC_NO_HIT) report(i, "closest hit before the closest hit");
    }
  }
  if (failures > 5) result.errors += std::to_string(failures) + " failures in all\n";
  return result;
}

std::vector<gpu::Hit> brute_force_all(const Scene& scene, const std::vector<gpu::Ray>& rays) {
  std::vector<gpu::Hit> hits(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = brute_force(scene, rays[i]);
  return hits;
}

BvhBuildOptions options_for(std::uint32_t width, std::uint32_t leaf) {
  BvhBuildOptions o;
  o.width = width;
  o.max_leaf_size = leaf;
  return o;
}

// Brute force once per scene, then every configuration.
void check_scene(const Scene& scene, std::uint32_t ray_count, std::uint32_t seed,
                 const std::vector<std::pair<std::uint32_t, std::uint32_t>>& configs) {
  const std::vector<gpu::Ray> rays = test::random_rays(scene, ray_count, seed);
  const std::vector<gpu::Hit> expected = brute_force_all(scene, rays);
  for (const auto& [width, leaf] : configs) {
    SCOPED_TRACE("width " + std::to_string(width) + " leaf " + std::to_string(leaf));
    const WideBvh bvh = build_wide_bvh(scene, options_for(width, leaf));
    const Comparison c = compare_with_brute_force(scene, bvh, rays, expected);
    EXPECT_EQ(c.errors, "");
    EXPECT_LE(c.near_ties, ray_count / 100);
    // The aimed rays mostly hit, the random ones mostly miss: both paths are covered.
    EXPECT_GT(c.hits, ray_count / 3);
    EXPECT_LT(c.hits, ray_count);
  }
}

const std::vector<std::pair<std::uint32_t, std::uint32_t>> kAllConfigs = {
    {2, 1}, {2, 4}, {2, 8}, {4, 1}, {4, 4}, {4, 8}, {8, 1}, {8, 4}, {8, 8}};
const std::vector<std::pair<std::uint32_t, std::uint32_t>> kSomeConfigs = {{2, 1}, {4, 4}, {8, 8}};

TEST(ClosestHit, MatchesBruteForceOnRandomTriangles) {
  check_scene(test::random_triangles(3000, 21), 3000, 1, kAllConfigs);
}

TEST(ClosestHit, MatchesBruteForceWithCoincidentCentroids) {
  Scene scene = test::random_triangles(500, 22);
  test::add_coincident_cluster(scene, 200, glm::vec3(0.5f, -1.0f, 2.0f), 3);
  check_scene(scene, 2000, 2, kSomeConfigs);
}

TEST(ClosestHit, MatchesBruteForceOnTinyScenes) {
  for (std::uint32_t n : {1u, 2u, 17u}) {
    SCOPED_TRACE(std::to_string(n) + " triangles");
    const Scene scene = test::random_triangles(n, 100 + n);
    const std::vector<gpu::Ray> rays = test::random_rays(scene, 600, n);
    const std::vector<gpu::Hit> expected = brute_force_all(scene, rays);
    for (const auto& [width, leaf] : kAllConfigs)
      EXPECT_EQ(compare_with_brute_force(scene, build_wide_bvh(scene, options_for(width, leaf)), rays, expected).errors,
                "");
  }
}

TEST(ClosestHit, MatchesBruteForceOnDefaultScene) {
  check_scene(make_default_scene(), 1500, 3, kSomeConfigs);
}

TEST(ClosestHit, MatchesBruteForceOnSharedScenes) {
  for (const char* name : {"scan_stanford_bunny/stanford-bunny.obj", "arch_openarena_oacmpdm1_crypt/oacmpdm1.glb",
                           "hair_tressfx_testhair1/testhair1_ribbons.glb"}) {
    SUBCULL_REQUIRE_SHARED_SCENE(path, name);
    SCOPED_TRACE(name);
    check_scene(shared_scene_cached(path), 1500, 4, kSomeConfigs);
  }
}

TEST(Counters, OneTriangleCountsExactly) {
  Scene scene;
  test::add_triangle(scene, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  const WideBvh bvh = build_wide_bvh(scene);
  TraceCounters c;
  const gpu::Hit hit = closest_hit(bvh, make_ray({0.25f, 0.25f, 1}, {0, 0, -1}), c);
  EXPECT_EQ(hit.prim, 0u);
  EXPECT_EQ(hit.t, 1.0f);
  TraceCounters want;
  want.rays = want.nodes_visited = want.box_tests = want.box_hits = want.tri_tests = want.tri_hits = 1;
  EXPECT_EQ(c, want);

  // Misses the box: the root is still visited, its child tested.
  c = {};
  EXPECT_EQ(closest_hit(bvh, make_ray({5, 5, 1}, {0, 0, -1}), c).prim, gpu::SC_NO_HIT);
  want = {};
  want.rays = want.nodes_visited = want.box_tests = 1;
  EXPECT_EQ(c, want);
  // Hits the box but not the triangle.
  c = {};
  EXPECT_FALSE(any_hit(bvh, make_ray({0.9f, 0.9f, 1}, {0, 0, -1}), c));
  want.box_hits = want.tri_tests = 1;
  EXPECT_EQ(c, want);
  // An unbuilt BVH misses everything.
  c = {};
  EXPECT_EQ(closest_hit(WideBvh{}, make_ray({0.25f, 0.25f, 1}, {0, 0, -1}), c).prim, gpu::SC_NO_HIT);
  want = {};
  want.rays = 1;
  EXPECT_EQ(c, want);
  // An empty segment visits nothing.
  c = {};
  EXPECT_FALSE(any_hit(bvh, make_ray({0.25f, 0.25f, 1}, {0, 0, -1}, 2.0f, 1.0f), c));
  want = {};
  want.rays = 1;
  EXPECT_EQ(c, want);
}

// Axis-aligned rays lying in the planes of the box's faces (0 * inf = NaN in the slab
// test, on every axis in turn) still find the triangle edges and vertices there.
TEST(Traversal, RaysInBoxFacePlanesHit) {
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    auto point = [&](float u, float w) {
      glm::vec3 p(0.0f);
      p[b] = u;
      p[c] = w;
      return p;
    };
    Scene scene;
    test::add_triangle(scene, point(0, 0), point(1, 0), point(0, 1));
    const WideBvh bvh = build_wide_bvh(scene);
    const glm::vec2 targets[] = {{0, 0.25f}, {0.25f, 0}, {1, 0}, {0, 1}, {0, 0}, {0.5f, 0.5f}};
    for (const glm::vec2& target : targets)
      for (const float zero : {0.0f, -0.0f})
        for (const float sign : {-1.0f, 1.0f}) {
          glm::vec3 d(zero);
          d[a] = sign;
          const gpu::Ray ray = make_ray(point(target.x, target.y) - 2.0f * d, d);
          SCOPED_TRACE("axis " + std::to_string(a) + " target " + std::to_string(target.x) + " " +
                       std::to_string(target.y) + " zero " + std::to_string(zero) + " sign " + std::to_string(sign));
          TraceCounters counters;
          EXPECT_EQ(brute_force(scene, ray).t, 2.0f);
          EXPECT_EQ(closest_hit(bvh, ray, counters).t, 2.0f);
          EXPECT_TRUE(any_hit(bvh, ray, counters));
        }
  }
}

TEST(Counters, SaneAndBatchEqualsSingleRays) {
  const Scene scene = test::random_triangles(20000, 31);
  const WideBvh bvh = build_wide_bvh(scene);
  const std::vector<gpu::Ray> rays = test::random_rays(scene, 5000, 5);

  TraceCounters single, single_any;
  std::vector<gpu::Hit> single_hits(rays.size());
  std::vector<std::uint8_t> single_occluded(rays.size());
  std::uint64_t hit_rays = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    single_hits[i] = closest_hit(bvh, rays[i], single);
    single_occluded[i] = any_hit(bvh, rays[i], single_any) ? 1 : 0;
    hit_rays += single_hits[i].prim != gpu::SC_NO_HIT;
  }
  for (const TraceCounters& c : {single, single_any}) {
    EXPECT_EQ(c.rays, rays.size());
    EXPECT_GE(c.nodes_visited, c.rays);
    EXPECT_LE(c.box_hits, c.box_tests);
    EXPECT_LE(c.tri_hits, c.tri_tests);
    EXPECT_GE(c.tri_hits, hit_rays);
    EXPECT_EQ(c.children_culled, 0u);
    EXPECT_EQ(c.intersections(), c.box_tests + c.tri_tests);
  }
  EXPECT_EQ(single_any.tri_hits, hit_rays);  // any hit stops at its first
  EXPECT_LT(single_any.tri_tests, single.tri_tests);
  EXPECT_GT(hit_rays, rays.size() / 3);

  for (std::uint32_t threads : {1u, 2u, 3u, 0u}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    TraceCounters batch, batch_any;
    std::vector<gpu::Hit> hits(rays.size());
    std::vector<std::uint8_t> occluded(rays.size(), 7);
    closest_hits(bvh, rays, hits, batch, threads);
    any_hits(bvh, rays, occluded, batch_any, threads);
    EXPECT_EQ(batch, single);
    EXPECT_EQ(batch_any, single_any);
    EXPECT_EQ(occluded, single_occluded);
    for (std::size_t i = 0; i < rays.size(); ++i)
      ASSERT_TRUE(hits[i].t == single_hits[i].t && hits[i].prim == single_hits[i].prim && hits[i].u == single_hits[i].u &&
                  hits[i].v == single_hits[i].v) << "ray " << i;
  }
  // The batch adds to the counters it is given.
  TraceCounters twice = single;
  std::vector<gpu::Hit> hits(rays.size());
  closest_hits(bvh, rays, hits, twice, 2);
  EXPECT_EQ(twice.rays, 2 * single.rays);
  EXPECT_EQ(twice.tri_tests, 2 * single.tri_tests);
}

// Nearest child first, and skipping entries beyond the closest hit: a ray through a
// row of 64 parallel triangles tests only the first one.
TEST(Traversal, VisitsNearestFirstAndStopsBehindTheHit) {
  Scene scene;
  for (int k = 1; k <= 64; ++k) {
    const float x = static_cast<float>(k);
    test::add_triangle(scene, {x, -1, -1}, {x, 1, -1}, {x, 0, 1});
  }
  for (const auto& [width, leaf] : kSomeConfigs) {
    SCOPED_TRACE("width " + std::to_string(width) + " leaf " + std::to_string(leaf));
    const WideBvh bvh = build_wide_bvh(scene, options_for(width, leaf));
    for (const float sign : {1.0f, -1.0f}) {
      const gpu::Ray ray = make_ray({sign > 0 ? 0.0f : 65.0f, 0.0f, 0.0f}, {sign, 0.0f, 0.0f});
      TraceCounters c;
      const gpu::Hit hit = closest_hit(bvh, ray, c);
      EXPECT_EQ(hit.prim, sign > 0 ? 0u : 63u);
      EXPECT_EQ(hit.t, 1.0f);
      EXPECT_LE(c.tri_tests, leaf);  // only the first leaf (in any order inside it)
      EXPECT_GE(c.tri_hits, 1u);
      EXPECT_LE(c.nodes_visited, bvh.stats.depth);  // one root-to-leaf path
      TraceCounters a;
      EXPECT_TRUE(any_hit(bvh, ray, a));
      EXPECT_EQ(a.tri_hits, 1u);
      EXPECT_LE(a.tri_tests, leaf);
    }
  }
}

TEST(CullingHook, RejectingEverythingCullsEveryHitChild) {
  const Scene scene = test::random_triangles(2000, 41);
  const WideBvh bvh = build_wide_bvh(scene);
  TraceCounters c;
  for (const gpu::Ray& ray : test::random_rays(scene, 500, 6)) {
    EXPECT_EQ(closest_hit_filtered(bvh, ray, c, [](std::uint32_t, float, float) { return false; }).prim,
              gpu::SC_NO_HIT);
    EXPECT_FALSE(any_hit_filtered(bvh, ray, c, [](std::uint32_t, float, float) { return false; }));
  }
  EXPECT_EQ(c.rays, 1000u);
  EXPECT_EQ(c.nodes_visited, c.rays);  // only the root
  EXPECT_GT(c.box_hits, 0u);
  EXPECT_EQ(c.children_culled, c.box_hits);
  EXPECT_EQ(c.tri_tests, 0u);
}

// Culling every third leaf record hides exactly those leaves' triangles.
TEST(CullingHook, CulledLeavesHideTheirTriangles) {
  const Scene scene = test::random_triangles(3000, 42);
  const WideBvh bvh = build_wide_bvh(scene, options_for(4, 4));
  std::vector<std::uint8_t> culled_record(bvh.children.size(), 0);
  Scene visible;
  std::vector<std::uint32_t> visible_prim;
  std::uint32_t culled = 0;
  for (std::size_t r = 0; r < bvh.children.size(); ++r) {
    const std::uint32_t ref = bvh.children[r].ref;
    if (!gpu::is_leaf(ref)) continue;
    culled_record[r] = (culled++ % 3 == 0) ? 1 : 0;
    if (culled_record[r]) continue;
    for (std::uint32_t i = gpu::leaf_first(ref); i < gpu::leaf_first(ref) + gpu::leaf_count(ref); ++i) {
      const gpu::Triangle& t = bvh.triangles[i];
      test::add_triangle(visible, t.v0, t.v1, t.v2);
      visible_prim.push_back(t.prim);
    }
  }
  ASSERT_LT(visible.triangles.size(), scene.triangles.size());
  auto filter = [&](std::uint32_t record, float t_entry, float t_exit) {
    EXPECT_LE(t_entry, t_exit);
    return culled_record[record] == 0;
  };
  TraceCounters c;
  int hits = 0;
  for (const gpu::Ray& ray : test::random_rays(scene, 1500, 7)) {
    const gpu::Hit want = brute_force(visible, ray);
    const gpu::Hit got = closest_hit_filtered(bvh, ray, c, filter);
    ASSERT_EQ(got.t, want.t);
    if (want.prim == gpu::SC_NO_HIT) continue;
    ++hits;
    EXPECT_EQ(got.prim, visible_prim[want.prim]);
    EXPECT_TRUE(any_hit_filtered(bvh, ray, c, filter));
  }
  EXPECT_GT(hits, 100);
  EXPECT_GT(c.children_culled, 0u);
}

// Rays from outside a closed convex mesh through its vertices and edges always hit,
// at the distance brute force finds (up to rounding: several triangles meet there).
TEST(Watertight, IcosphereVerticesAndEdges) {
  const Scene scene = test::icosphere(4);
  const WideBvh bvh = build_wide_bvh(scene, options_for(4, 4));
  std::mt19937 rng(51);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), distance(0.5f, 5.0f);
  // From outside, within 30 degrees of the normal at p: the ray enters the mesh at p,
  // never grazing it (lines through a vertex of a convex polyhedron can touch it there
  // only, for a set of directions of positive measure).
  auto outside = [&](const glm::vec3& p) {
    const glm::vec3 jitter(unit(rng), unit(rng), unit(rng));
    return p + distance(rng) * (glm::normalize(p) + 0.5f * jitter / std::max(1.0f, glm::length(jitter)));
  };
  std::vector<gpu::Ray> rays;
  for (const glm::vec3& p : scene.positions) {
    const glm::vec3 o = outside(p);
    rays.push_back(make_ray(o, p - o));
    // Axis-aligned, from the side the vertex faces (not grazing).
    for (int a = 0; a < 3; ++a) {
      if (std::abs(p[a]) < 0.3f) continue;
      glm::vec3 d(0.0f);
      d[a] = p[a] > 0.0f ? -1.0f : 1.0f;
      rays.push_back(make_ray(p - 3.0f * d, d));
    }
  }
  for (const glm::uvec3& t : scene.triangles)
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = 0.5f * (scene.positions[t[k]] + scene.positions[t[(k + 1) % 3]]);
      const glm::vec3 o = outside(p);
      rays.push_back(make_ray(o, p - o));
    }
  TraceCounters c;
  int misses = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const gpu::Hit want = brute_force(scene, rays[i]);
    const gpu::Hit got = closest_hit(bvh, rays[i], c);
    const bool occluded = any_hit(bvh, rays[i], c);
    if (want.prim == gpu::SC_NO_HIT || got.prim == gpu::SC_NO_HIT || !occluded) {
      if (++misses <= 5)
        ADD_FAILURE() << "ray " << i << " leaked: brute force " << (want.prim != gpu::SC_NO_HIT) << ", closest "
                      << (got.prim != gpu::SC_NO_HIT) << ", any " << occluded;
      continue;
    }
    EXPECT_NEAR(got.t, want.t, 1e-5f * want.t) << "ray " << i;
  }
  EXPECT_EQ(misses, 0);
  EXPECT_GT(rays.size(), 20000u);
}

// Rays through interior vertices and edge points of a flat grid hit, including axis-
// aligned ones, whose origin lies in the planes of box faces.
TEST(Watertight, FlatGridVerticesAndEdges) {
  const std::uint32_t n = 33;
  const Scene scene = test::flat_grid(n, 61);
  std::mt19937 rng(62);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), height(0.5f, 10.0f);
  std::vector<gpu::Ray> rays;
  auto add_rays_at = [&](const glm::vec3& p) {
    const float side = unit(rng) < 0.0f ? -1.0f : 1.0f;
    const glm::vec3 o = p + glm::vec3(unit(rng) * 5.0f, unit(rng) * 5.0f, side * height(rng));
    rays.push_back(make_ray(o, p - o));
    rays.push_back(make_ray(p + glm::vec3(0, 0, side * height(rng)), {0, 0, -side}));
    rays.push_back(make_ray(p + glm::vec3(0, 0, side * height(rng)), {-0.0f, -0.0f, -side}));
    const glm::vec3 tilted(unit(rng) < 0.0f ? 0.0f : -0.0f, unit(rng), -side);  // zero x component
    rays.push_back(make_ray(p - 2.0f * tilted, tilted));
  };
  for (std::uint32_t y = 1; y + 1 < n; ++y)
    for (std::uint32_t x = 1; x + 1 < n; ++x) {
      const std::uint32_t i = y * n + x;
      add_rays_at(scene.positions[i]);
      add_rays_at(0.5f * (scene.positions[i] + scene.positions[i + 1]));
      add_rays_at(0.5f * (scene.positions[i] + scene.positions[i + n]));
      add_rays_at(0.5f * (scene.positions[i] + scene.positions[i + n + 1]));
    }
  for (const auto& [width, leaf] : kSomeConfigs) {
    SCOPED_TRACE("width " + std::to_string(width) + " leaf " + std::to_string(leaf));
    const WideBvh bvh = build_wide_bvh(scene, options_for(width, leaf));
    TraceCounters c;
    int misses = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const bool brute = brute_force(scene, rays[i]).prim != gpu::SC_NO_HIT;
      const bool hit = closest_hit(bvh, rays[i], c).prim != gpu::SC_NO_HIT && any_hit(bvh, rays[i], c);
      if ((!brute || !hit) && ++misses <= 5) ADD_FAILURE() << "ray " << i << " leaked (brute force " << brute << ")";
    }
    EXPECT_EQ(misses, 0);
  }
}

}  // namespace
}  // namespace subcull
