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
#include "scene/scene.h"
#include "trace/cpu_tracer.h"
#include "trace/traversal.h"

namespace subcull::test {

// A scene and its BVH, loaded once per process.
struct TestScene {
  Scene scene;
  WideBvh bvh;
  std::map<std::string, std::unique_ptr<CullData>> culls;

  // LUT ray masks with exact object masks, through the optimized codebook or raw.
  const CullData& cull(int res, bool compressed = true) {
    const std::string key = std::to_string(res) + (compressed ? "cb" : "raw");
    auto it = culls.find(key);
    if (it == culls.end()) {
      CullConfig c;
      c.ray_mask = RayMaskMode::lut;
      c.res = res;
      c.compressed = compressed;
      c.codebook = CodebookKind::optimized;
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

// Incoherent rays that reach every branch of the traversal and the culling: origins
// inside and around the bounds with random directions (many start inside boxes: the
// inner-cell LUT), rays aimed at triangle centroids and vertices from outside,
// directions with zero components (with origins exactly on child box planes, so the
// slab test sees 0 * inf = NaN), and [tmin, tmax] windows.
inline std::vector<gpu::Ray> random_rays(const TestScene& ts, std::uint32_t count, std::uint32_t seed) {
  const Scene& scene = ts.scene;
  std::mt19937 rng(seed);
  const Aabb b = scene.bounds();
  const glm::vec3 centre = b.center(), half = 0.5f * b.extent();
  const float radius = glm::length(half) * 2.0f + 1e-3f;
  const float inf = std::numeric_limits<float>::infinity();
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), fraction(0.0f, 1.0f);
  std::uniform_int_distribution<std::size_t> pick(0, scene.triangles.size() - 1);
  std::uniform_int_distribution<std::size_t> pick_child(0, ts.bvh.children.size() - 1);
  std::uniform_int_distribution<int> axis(0, 2);
  auto direction = [&] {
    for (;;) {
      const glm::vec3 d(unit(rng), unit(rng), unit(rng));
      const float l = glm::length(d);
      if (l > 0.1f && l <= 1.0f) return d / l;
    }
  };
  auto inside = [&] { return centre + 1.2f * half * glm::vec3(unit(rng), unit(rng), unit(rng)); };
  auto centroid = [&] {
    const std::size_t t = pick(rng);
    return (scene_vertex(scene, t, 0) + scene_vertex(scene, t, 1) + scene_vertex(scene, t, 2)) / 3.0f;
  };
  std::vector<gpu::Ray> rays;
  rays.reserve(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    switch (i % 7) {
      case 0: rays.push_back({inside(), 0.0f, direction(), inf}); break;
      case 1: {
        const glm::vec3 o = centre + radius * direction();
        rays.push_back({o, 0.0f, centroid() - o, inf});
        break;
      }
      case 2: {  // at a vertex: shared edges and vertices, the watertight fallback
        const glm::vec3 o = centre + radius * direction();
        const std::size_t t = pick(rng);
        rays.push_back({o, 0.0f, scene_vertex(scene, t, axis(rng)) - o, inf});
        break;
      }
      case 3: {  // one or two zero direction components
        glm::vec3 d = direction();
        d[axis(rng)] = 0.0f;
        if (fraction(rng) < 0.3f) d[axis(rng)] = 0.0f;
        if (d == glm::vec3(0.0f)) d.x = 1.0f;
        rays.push_back({inside(), 0.0f, d, inf});
        break;
      }
      case 4: {  // origin on a child box plane, parallel to it: NaN slabs
        const gpu::BvhChild& c = ts.bvh.children[pick_child(rng)];
        const int a = axis(rng);
        glm::vec3 o = c.lo + (c.hi - c.lo) * glm::vec3(fraction(rng), fraction(rng), fraction(rng));
        o[a] = fraction(rng) < 0.5f ? c.lo[a] : c.hi[a];
        glm::vec3 d = direction();
        d[a] = 0.0f;
        if (d == glm::vec3(0.0f)) d[(a + 1) % 3] = 1.0f;
        o -= d * (radius * fraction(rng));
        rays.push_back({o, 0.0f, d, inf});
        break;
      }
      case 5: {  // a window around a target
        const glm::vec3 o = inside(), target = centroid();
        const glm::vec3 d = target - o;
        rays.push_back({o, 0.5f * fraction(rng), d, 0.5f + fraction(rng)});
        break;
      }
      default: {  // secondary-like: from a triangle point, tmin just above 0
        const std::size_t t = pick(rng);
        float w1 = fraction(rng), w2 = fraction(rng);
        if (w1 + w2 > 1.0f) w1 = 1.0f - w1, w2 = 1.0f - w2;
        const glm::vec3 p = scene_vertex(scene, t, 0) + w1 * (scene_vertex(scene, t, 1) - scene_vertex(scene, t, 0)) +
                            w2 * (scene_vertex(scene, t, 2) - scene_vertex(scene, t, 0));
        rays.push_back({p, 1e-4f * radius, direction(), inf});
        break;
      }
    }
  }
  return rays;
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
