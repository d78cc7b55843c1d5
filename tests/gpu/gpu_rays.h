// gpu_rays.h: scene cache, ray sets, CPU references and hit comparison of the GPU
// tests and the GPU benchmark (no GoogleTest here).
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <ostream>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "bvh/bvh.h"
#include "common/error.h"
#include "common/parallel.h"
#include "cull/culling.h"
#include "gpu/gpu_tracer.h"
#include "random_rays.h"
#include "scene/scene.h"
#include "trace/cpu_tracer.h"
#include "trace/traversal.h"

namespace subcull::test {

// A scene and its BVH, loaded once per process.
struct TestScene {
  Scene scene;
  WideBvh bvh;
  std::map<std::string, std::unique_ptr<CullData>> culls;

  // LUT ray masks with exact object masks, through the optimized codebook or raw, and
  // optionally triangle masks (the extension).
  const CullData& cull(int res, bool compressed = true, bool triangle_masks = false) {
    const std::string key = std::to_string(res) + (compressed ? "cb" : "raw") + (triangle_masks ? "tri" : "");
    auto it = culls.find(key);
    if (it == culls.end()) {
      CullConfig c;
      c.ray_mask = RayMaskMode::lut;
      c.res = res;
      c.compressed = compressed;
      c.codebook = CodebookKind::optimized;
      c.triangle_masks = triangle_masks;
      it = culls.emplace(key, std::make_unique<CullData>(build_cull_data(bvh, c))).first;
    }
    return *it->second;
  }
};

inline TestScene& default_scene() {
  static TestScene s = [] {
    TestScene t;
    t.scene = make_default_scene();
    t.bvh = build_wide_bvh(t.scene);
    return t;
  }();
  return s;
}

inline TestScene& file_scene(const std::filesystem::path& path) {
  static std::map<std::string, std::unique_ptr<TestScene>> cache;
  auto& slot = cache[path.string()];
  if (!slot) {
    slot = std::make_unique<TestScene>();
    LoadOptions quiet;
    quiet.warn = [](const std::string&) {};
    slot->scene = load_scene(path, quiet);
    slot->bvh = build_wide_bvh(slot->scene);
  }
  return *slot;
}

inline glm::vec3 scene_vertex(const Scene& s, std::size_t tri, int k) { return s.positions[s.triangles[tri][k]]; }

// A ray along +z through `layers` triangles it misses (each covers the corner x + y >=
// 0.2 of the square [-0.8, 1]^2, so every one's box holds the ray) and into one it hits
// behind them: its traversal visits every box, one long ray (the driver's loop limit
// tests: gpu_tracer_test.cpp, gpu_render_test.cpp).
inline Scene box_maze_scene(std::uint32_t layers) {
  Scene s;
  s.source = "box maze";
  auto triangle = [&](glm::vec3 a, glm::vec3 b, glm::vec3 c) {
    const auto first = static_cast<std::uint32_t>(s.positions.size());
    s.positions.insert(s.positions.end(), {a, b, c});
    s.source_index.push_back(static_cast<std::uint32_t>(s.triangles.size()));
    s.triangles.push_back({first, first + 1, first + 2});
    s.material_ids.push_back(0);
  };
  for (std::uint32_t i = 0; i < layers; ++i) {
    const float z = 1.0f + 1e-3f * float(i);
    triangle({-0.8f, 1.0f, z}, {1.0f, 1.0f, z}, {1.0f, -0.8f, z});
  }
  const float back = 2.0f + 1e-3f * float(layers);
  triangle({-1.0f, -1.0f, back}, {1.0f, -1.0f, back}, {0.0f, 1.0f, back});
  s.materials.resize(1);
  return s;
}

// Camera-like rays: from one eye outside the bounds to random points inside them.
inline std::vector<gpu::Ray> camera_rays(const Scene& scene, std::uint32_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const Aabb b = scene.bounds();
  const glm::vec3 centre = b.center(), half = 0.5f * b.extent();
  const glm::vec3 eye = centre + glm::vec3(0.6f, 0.5f, 1.8f) * glm::length(half);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::vector<gpu::Ray> rays(count);
  for (gpu::Ray& r : rays) {
    const glm::vec3 target = centre + half * glm::vec3(unit(rng), unit(rng), unit(rng));
    r = {eye, 0.0f, glm::normalize(target - eye), std::numeric_limits<float>::infinity()};
  }
  return rays;
}

// The CPU reference: closest (or any) hits and counters, with the culling filter when
// `cull` is given. Two threads, counters summed.
struct CpuResult {
  std::vector<gpu::Hit> hits;
  TraceCounters counters;
};
inline CpuResult cpu_trace(const WideBvh& bvh, const CullData* cull, std::span<const gpu::Ray> rays,
                           bool any = false) {
  CpuResult r;
  r.hits.resize(rays.size());
  std::vector<TraceCounters> partial(resolve_threads(0));
  parallel_for(rays.size(), 256, 0, [&](std::size_t begin, std::size_t end, std::uint32_t t) {
    for (std::size_t i = begin; i < end; ++i) {
      gpu::Hit h{std::numeric_limits<float>::infinity(), gpu::SC_NO_HIT, 0.0f, 0.0f};
      if (cull) {
        const RayCuller culler(bvh, *cull, rays[i]);
        if (any) h.prim = any_hit_filtered(bvh, rays[i], partial[t], culler) ? 0u : gpu::SC_NO_HIT;
        else h = closest_hit_filtered(bvh, rays[i], partial[t], culler);
      } else {
        if (any) h.prim = subcull::any_hit(bvh, rays[i], partial[t]) ? 0u : gpu::SC_NO_HIT;
        else h = closest_hit(bvh, rays[i], partial[t]);
      }
      r.hits[i] = h;
    }
  });
  for (const TraceCounters& p : partial) r.counters += p;
  return r;
}

inline std::vector<gpu::Hit> gpu_trace(gpu::GpuTracer& tracer, std::span<const gpu::Ray> rays,
                                       TraceCounters& counters, bool any = false) {
  std::vector<gpu::Hit> hits(rays.size());
  tracer.trace(rays, hits, counters, any);
  return hits;
}

// How closely GPU hits match the reference.
struct HitComparison {
  std::size_t rays = 0, hits = 0;
  std::size_t prim_mismatches = 0;  // different triangle (or hit vs miss)
  std::size_t bit_exact = 0;        // t, u, v and prim identical bit for bit
  double max_t_rel_error = 0.0;
  std::string first_mismatch;
};

inline HitComparison compare_hits(std::span<const gpu::Hit> expected, std::span<const gpu::Hit> actual,
                                  std::span<const gpu::Ray> rays) {
  HitComparison c;
  c.rays = expected.size();
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const gpu::Hit& e = expected[i];
    const gpu::Hit& a = actual[i];
    if (e.prim != gpu::SC_NO_HIT) ++c.hits;
    if (std::memcmp(&e, &a, sizeof e) == 0) {
      ++c.bit_exact;
      continue;
    }
    if (e.prim != a.prim) {
      if (c.prim_mismatches++ == 0) {
        const gpu::Ray& r = rays[i];
        char text[512];
        std::snprintf(text, sizeof text,
                      "ray %zu o=(%.9g %.9g %.9g) d=(%.9g %.9g %.9g) [%.9g, %.9g]: cpu prim %u t %.9g, gpu prim %u t %.9g",
                      i, r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.tmin, r.tmax, e.prim, e.t,
                      a.prim, a.t);
        c.first_mismatch = text;
      }
      continue;
    }
    if (e.prim != gpu::SC_NO_HIT)
      c.max_t_rel_error = std::max(c.max_t_rel_error, std::abs(double(e.t) - double(a.t)) / std::abs(double(e.t)));
  }
  return c;
}

}  // namespace subcull::test

namespace subcull {
// GoogleTest prints counters with this (found by argument-dependent lookup).
inline void PrintTo(const TraceCounters& c, std::ostream* os) {
  *os << "{rays " << c.rays << ", nodes " << c.nodes_visited << ", box tests " << c.box_tests << ", box hits "
      << c.box_hits << ", culled " << c.children_culled << ", tri tests " << c.tri_tests << ", tri hits "
      << c.tri_hits << "}";
}
}  // namespace subcull
