// The aimed ray set of `subcull stats --aimed N` (make_aimed_rays): origins on a sphere
// around the scene, targets spread over the surface by area, so nearly every ray hits;
// and culling keeps every hit of these rays too.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "bvh/test_scenes.h"
#include "scene/scene.h"
#include "stats/stats.h"
#include "test_support.h"
#include "trace/cpu_tracer.h"

namespace subcull {
namespace {

TEST(AimedRays, StartOnTheSphereAroundTheSceneAndRepeatForASeed) {
  const Scene scene = make_default_scene();
  const std::vector<gpu::Ray> a = make_aimed_rays(scene, 2000, 7), b = make_aimed_rays(scene, 2000, 7);
  const std::vector<gpu::Ray> c = make_aimed_rays(scene, 2000, 8);
  ASSERT_EQ(a.size(), 2000u);
  const Aabb bounds = scene.bounds();
  const float radius = glm::length(bounds.extent());
  std::size_t same_as_other_seed = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].origin, b[i].origin);
    EXPECT_EQ(a[i].dir, b[i].dir);
    same_as_other_seed += a[i].origin == c[i].origin ? 1 : 0;
    EXPECT_NEAR(glm::length(a[i].origin - bounds.center()), radius, 1e-4f * radius);
    EXPECT_NEAR(glm::length(a[i].dir), 1.0f, 1e-5f);
    const glm::vec3 o = a[i].origin;  // outside the bounds: the sphere holds them
    EXPECT_FALSE(glm::all(glm::greaterThanEqual(o, bounds.lo)) && glm::all(glm::lessThanEqual(o, bounds.hi)));
  }
  EXPECT_EQ(same_as_other_seed, 0u);
  EXPECT_TRUE(make_aimed_rays(scene, 0, 7).empty());
}

// Two triangles in one plane, one three times the other's area: a ray aimed at a point
// of the plane crosses it once, so it hits the triangle it was aimed at, and three
// quarters of the rays hit the large one.
TEST(AimedRays, TargetsFollowTheTrianglesArea) {
  Scene scene;
  test::add_triangle(scene, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  test::add_triangle(scene, {3, 0, 0}, {6, 0, 0}, {3, 1, 0});
  const WideBvh bvh = build_wide_bvh(scene);
  const std::vector<gpu::Ray> rays = make_aimed_rays(scene, 20000, 1);
  std::vector<gpu::Hit> hits(rays.size());
  TraceCounters counters;
  closest_hits(bvh, rays, hits, counters);
  std::size_t large = 0, missed = 0;
  for (const gpu::Hit& h : hits) {
    missed += h.prim == gpu::SC_NO_HIT ? 1 : 0;
    large += h.prim == 1 ? 1 : 0;
  }
  EXPECT_LE(missed, 2u);  // only a target on an edge may slip past in floating point
  // 20000 draws of p = 0.75: a standard deviation of 0.0031, so this is 5 of them.
  EXPECT_NEAR(double(large) / double(rays.size()), 0.75, 0.015);
}

// On hair, where most camera rays pass between the strands, the aimed rays hit, and
// culling keeps every one of their hits in every configuration.
TEST(AimedRays, HitTheHairAndCullingKeepsTheirHits) {
  SUBCULL_REQUIRE_SHARED_SCENE(path, "hair_tressfx_ponytail/ponytail_ribbons.glb");
  const Scene scene = load_scene(path, {[](const std::string&) {}});
  const WideBvh bvh = build_wide_bvh(scene);
  StatsRays rays = make_stats_rays(scene, bvh, 32, 32, 1);
  rays.aimed = make_aimed_rays(scene, 3000, 1);
  std::vector<gpu::Hit> hits(rays.aimed.size());
  TraceCounters counters;
  closest_hits(bvh, rays.aimed, hits, counters);
  std::size_t missed = 0;
  for (const gpu::Hit& h : hits) missed += h.prim == gpu::SC_NO_HIT ? 1 : 0;
  EXPECT_LE(missed, rays.aimed.size() / 200);  // at most 0.5%: targets on a strand's edge

  std::vector<CullConfig> configs = selected_configs(4, 0, "lut,dda", "exact,approx1", "raw,cb-opt");
  for (const CullConfig& c : selected_configs(6, 0, "lut", "exact", "raw,cb-opt")) configs.push_back(c);
  const StatsReport report = run_stats(scene, bvh, rays, configs);
  EXPECT_EQ(report.aimed_rays, rays.aimed.size());
  EXPECT_EQ(report.baseline.aimed.rays, rays.aimed.size());
  EXPECT_EQ(report.baseline.aimed.box_tests, counters.box_tests);  // the same traversal
  for (const ConfigStats& c : report.configs) {
    SCOPED_TRACE(c.config.name());
    EXPECT_EQ(c.mismatches, 0u);
    EXPECT_LT(c.aimed.intersections(), report.baseline.aimed.intersections());
    EXPECT_EQ(c.total().rays, report.baseline.total().rays);
  }
}

}  // namespace
}  // namespace subcull
