// trace_command_test.cpp: `subcull trace SCENE --rays IN --hits OUT [--any]`.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app_runner.h"
#include "bvh/bvh.h"
#include "io/ray_files.h"
#include "scene/scene.h"
#include "test_support.h"
#include "trace/cpu_tracer.h"

namespace subcull {
namespace {

namespace fs = std::filesystem;
using test::AppRun;
using test::run_app;
constexpr float kInf = std::numeric_limits<float>::infinity();

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// The file's vertices (0-based) and faces, in file order. Face 0 is degenerate, so the
// loader drops it and the kept triangles keep their file indices 1, 2, 3.
const glm::vec3 kVertices[] = {{0, 0, 0}, {4, 0, 0}, {4, 4, 0}, {0, 4, 0},
                               {1, 1, 1}, {3, 1, 1}, {1, 3, 1}};
const glm::uvec3 kFaces[] = {{0, 1, 1},   // 0: degenerate
                             {0, 1, 2},   // 1: ground z = 0, where y < x
                             {0, 2, 3},   // 2: ground z = 0, where y > x
                             {4, 5, 6}};  // 3: raised z = 1, x >= 1, y >= 1, x + y <= 4

void write_scene(const fs::path& path) {
  std::ofstream out(path);
  out << "# two ground triangles and one raised triangle, after a degenerate one\n";
  for (const glm::vec3& v : kVertices) out << "v " << v.x << " " << v.y << " " << v.z << "\n";
  for (const glm::uvec3& f : kFaces) out << "f " << f.x + 1 << " " << f.y + 1 << " " << f.z + 1 << "\n";
}

struct Expected {
  gpu::Ray ray;
  float t;             // +inf: a miss
  std::uint32_t prim;  // file order; SC_NO_HIT on a miss
};

gpu::Ray ray(glm::vec3 o, glm::vec3 d, float tmin = 0.0f, float tmax = 100.0f) {
  return gpu::Ray{o, tmin, d, tmax};
}

// Answers from the geometry alone: a ray along -z from height h over a z = c plane
// hits it at t = (h - c) / |d.z|.
std::vector<Expected> known_rays() {
  const glm::vec3 down(0, 0, -1);
  return {
      {ray({3.5f, 0.5f, 5.0f}, down), 5.0f, 1},                     // ground, y < x
      {ray({0.5f, 3.5f, 2.0f}, down), 2.0f, 2},                     // ground, y > x
      {ray({2.0f, 1.2f, 5.0f}, down), 4.0f, 3},                     // raised first
      {ray({2.0f, 1.2f, 5.0f}, down, 4.5f), 5.0f, 1},               // tmin past the raised one
      {ray({2.0f, 1.2f, 5.0f}, {0, 0, 1}), kInf, gpu::SC_NO_HIT},   // pointing away
      {ray({2.0f, 1.2f, 5.0f}, down, 0.0f, 3.5f), kInf, gpu::SC_NO_HIT},  // stops short
      {ray({5.0f, 5.0f, 1.0f}, down), kInf, gpu::SC_NO_HIT},        // beside the quad
      {ray({3.5f, 0.5f, 5.0f}, {0, 0, -2}), 2.5f, 1},               // t in units of dir
      {ray({5.5f, 0.5f, 2.0f}, {-1, 0, -1}), 2.0f, 1},              // oblique, to (3.5, 0.5, 0)
      {ray({0.5f, 3.5f, -1.0f}, {0, 0, 1}), 1.0f, 2},               // from below (no culling)
      {ray({1.5f, 2.0f, 0.5f}, {0, 0, 1}), 0.5f, 3},                // up into the raised one
  };
}

std::vector<gpu::Ray> rays_of(const std::vector<Expected>& e) {
  std::vector<gpu::Ray> rays;
  for (const Expected& x : e) rays.push_back(x.ray);
  return rays;
}

TEST(AppTrace, ClosestHitsOfAnObjSceneHaveTheGeometricAnswers) {
  const fs::path dir = test::temp_dir("app_trace_obj");
  const fs::path scene = dir / "scene.obj", rays_file = dir / "rays.bin", hits_file = dir / "hits.bin";
  write_scene(scene);
  const std::vector<Expected> expected = known_rays();
  write_rays(rays_file, rays_of(expected));
  for (const std::string width : {"4", "2", "8"}) {
    fs::remove(hits_file);
    const AppRun r = run_app({"trace", scene.string(), "--rays", rays_file.string(), "--hits",
                              hits_file.string(), "--bvh-width", width},
                             dir);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::vector<gpu::Hit> hits = read_hits(hits_file);
    ASSERT_EQ(hits.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const Expected& e = expected[i];
      const gpu::Hit& h = hits[i];
      SCOPED_TRACE("width " + width + ", ray " + std::to_string(i));
      EXPECT_EQ(h.prim, e.prim);
      if (e.prim == gpu::SC_NO_HIT) {
        EXPECT_EQ(h.t, kInf);
        continue;
      }
      EXPECT_NEAR(h.t, e.t, 1e-5f * e.t);
      // The barycentrics locate the hit point on the file's triangle.
      ASSERT_LT(h.prim, std::size(kFaces));
      EXPECT_GE(h.u, 0.0f);
      EXPECT_GE(h.v, 0.0f);
      EXPECT_LE(h.u + h.v, 1.0f + 1e-6f);
      const glm::uvec3 f = kFaces[h.prim];
      const glm::vec3 on_triangle = (1.0f - h.u - h.v) * kVertices[f.x] + h.u * kVertices[f.y] +
                                    h.v * kVertices[f.z];
      const glm::vec3 on_ray = e.ray.origin + e.t * e.ray.dir;
      EXPECT_NEAR(on_triangle.x, on_ray.x, 1e-5f);
      EXPECT_NEAR(on_triangle.y, on_ray.y, 1e-5f);
      EXPECT_NEAR(on_triangle.z, on_ray.z, 1e-5f);
    }
  }
}

TEST(AppTrace, AnyHitReportsTmaxForOccludedRaysAndInfinityOtherwise) {
  const fs::path dir = test::temp_dir("app_trace_any");
  const fs::path scene = dir / "scene.obj", rays_file = dir / "rays.bin", hits_file = dir / "hits.bin";
  write_scene(scene);
  std::vector<Expected> expected = known_rays();
  // Distinct tmax per ray (past every hit), so t = tmax tells the rays apart; ray 5
  // keeps its short tmax and stays unoccluded.
  for (std::size_t i = 0; i < expected.size(); ++i)
    if (i != 5) expected[i].ray.tmax = 50.0f + float(i);
  write_rays(rays_file, rays_of(expected));
  const AppRun r = run_app({"trace", scene.string(), "--rays", rays_file.string(), "--hits",
                            hits_file.string(), "--any"},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<gpu::Hit> hits = read_hits(hits_file);
  ASSERT_EQ(hits.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE("ray " + std::to_string(i));
    if (expected[i].prim == gpu::SC_NO_HIT) {
      EXPECT_EQ(hits[i].t, kInf);
      EXPECT_EQ(hits[i].prim, gpu::SC_NO_HIT);
    } else {
      EXPECT_EQ(hits[i].t, expected[i].ray.tmax);
      EXPECT_NE(hits[i].prim, gpu::SC_NO_HIT);
    }
  }
}

TEST(AppTrace, MatchesTheLibrarysClosestHitsOnTheDefaultScene) {
  const fs::path dir = test::temp_dir("app_trace_default");
  const fs::path rays_file = dir / "rays.bin", hits_file = dir / "hits.bin";
  const Scene scene = make_default_scene();
  const Aabb b = scene.bounds();
  std::mt19937 rng(20240601u);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  auto in_box = [&](const glm::vec3& lo, const glm::vec3& hi) {
    return lo + glm::vec3(unit(rng), unit(rng), unit(rng)) * (hi - lo);
  };
  std::vector<gpu::Ray> rays;
  const glm::vec3 margin(3.0f);
  for (int i = 0; i < 3000; ++i) {
    gpu::Ray r{};
    r.origin = in_box(b.lo - margin, b.hi + margin);
    if (i % 2 == 0) {
      r.dir = glm::normalize(glm::vec3(gauss(rng), gauss(rng), gauss(rng)));  // anywhere
    } else {
      r.dir = in_box(b.lo, b.hi) - r.origin;  // at a point inside the bounds, not unit length
      if (glm::length(r.dir) < 1e-3f) r.dir = glm::vec3(0, -1, 0);
    }
    r.tmin = i % 5 == 0 ? 0.5f : 0.0f;
    r.tmax = i % 7 == 0 ? 0.8f : kInf;
    rays.push_back(r);
  }
  write_rays(rays_file, rays);
  const AppRun r = run_app({"trace", "default", "--rays", rays_file.string(), "--hits",
                            hits_file.string()},
                           dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<gpu::Hit> app = read_hits(hits_file);
  ASSERT_EQ(app.size(), rays.size());

  const WideBvh bvh = build_wide_bvh(scene, BvhBuildOptions{});
  std::vector<gpu::Hit> lib(rays.size());
  TraceCounters counters;
  closest_hits(bvh, rays, lib, counters);
  std::size_t hit_count = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    SCOPED_TRACE("ray " + std::to_string(i));
    gpu::Hit expected = lib[i];
    if (expected.prim != gpu::SC_NO_HIT) {
      ASSERT_LT(expected.prim, scene.source_index.size());
      expected.prim = scene.source_index[expected.prim];
      ++hit_count;
      EXPECT_GE(expected.t, rays[i].tmin);
      EXPECT_LE(expected.t, rays[i].tmax);
    } else {
      EXPECT_EQ(expected.t, kInf);
    }
    EXPECT_EQ(app[i].t, expected.t);
    EXPECT_EQ(app[i].prim, expected.prim);
    EXPECT_EQ(app[i].u, expected.u);
    EXPECT_EQ(app[i].v, expected.v);
  }
  // The ray set means something: both hits and misses, in numbers.
  EXPECT_GT(hit_count, rays.size() / 5);
  EXPECT_LT(hit_count, rays.size() - rays.size() / 10);
}

TEST(AppTrace, BadRayFilesAreExitTwoWithOneLine) {
  const fs::path dir = test::temp_dir("app_trace_bad_rays");
  const fs::path scene = dir / "scene.obj", hits_file = dir / "hits.bin";
  write_scene(scene);
  // Missing.
  const fs::path missing = dir / "no_rays_here.bin";
  AppRun r = run_app({"trace", scene.string(), "--rays", missing.string(), "--hits",
                      hits_file.string()},
                     dir);
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_TRUE(contains(r.err, missing.string())) << r.err;
  // A ray with tmin > tmax at index 2.
  std::vector<gpu::Ray> rays(4, ray({1, 1, 1}, {0, 0, -1}));
  rays[2].tmin = 9.0f;
  rays[2].tmax = 1.0f;
  const fs::path bad = dir / "bad_rays.bin";
  write_rays(bad, rays);
  r = run_app({"trace", scene.string(), "--rays", bad.string(), "--hits", hits_file.string()}, dir);
  EXPECT_EQ(r.exit_code, 2);
  ASSERT_EQ(r.err_lines().size(), 1u) << r.err;
  EXPECT_TRUE(contains(r.err, bad.string())) << r.err;
  EXPECT_TRUE(contains(r.err, "ray 2")) << r.err;
  EXPECT_FALSE(fs::exists(hits_file));
  // Missing --hits.
  r = run_app({"trace", scene.string(), "--rays", bad.string()}, dir);
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace subcull
