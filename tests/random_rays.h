// random_rays.h: the incoherent ray mix of the traversal tests (CPU against brute force,
// GPU against CPU) and of the GPU ray-batch benchmark.
#pragma once
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"
#include "subcull_layout.h"

namespace subcull::test {

// Rays that reach every branch of the traversal and the culling, in ten kinds taken in
// turn: origins inside and around the bounds with random directions (many start inside
// boxes: the inner-cell LUT); rays aimed at triangle centroids and vertices from
// outside (shared edges and vertices: the watertight fallback); directions with zero
// components, +0 and -0, and axis-aligned ones; origins on a triangle's bounding plane
// travelling parallel to it (every child box face lies on such a plane, so the slab
// test sees 0 * inf = NaN); rays from a triangle point with tmin just above 0, as
// secondary rays; and [tmin, tmax] windows around a target.
inline std::vector<gpu::Ray> random_rays(const Scene& scene, std::uint32_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const Aabb b = scene.bounds();
  const glm::vec3 centre = b.center(), half = 0.5f * b.extent();
  const float radius = glm::length(half) * 2.0f + 1e-3f;
  const float inf = std::numeric_limits<float>::infinity();
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), fraction(0.0f, 1.0f);
  std::uniform_int_distribution<std::size_t> pick(0, scene.triangles.size() - 1);
  std::uniform_int_distribution<int> axis(0, 2);
  auto vertex = [&](std::size_t t, int k) { return scene.positions[scene.triangles[t][k]]; };
  auto direction = [&] {
    for (;;) {
      const glm::vec3 d(unit(rng), unit(rng), unit(rng));
      const float l = glm::length(d);
      if (l > 0.1f && l <= 1.0f) return d / l;
    }
  };
  auto outside = [&] { return centre + radius * direction(); };
  auto inside = [&] { return centre + 1.2f * half * glm::vec3(unit(rng), unit(rng), unit(rng)); };
  auto centroid = [&] {
    const std::size_t t = pick(rng);
    return (vertex(t, 0) + vertex(t, 1) + vertex(t, 2)) / 3.0f;
  };
  std::vector<gpu::Ray> rays;
  rays.reserve(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    const float zero = i % 20 < 10 ? 0.0f : -0.0f;
    switch (i % 10) {
      case 0: rays.push_back({inside(), 0.0f, direction(), inf}); break;
      case 1: {
        const glm::vec3 o = outside();
        rays.push_back({o, 0.0f, centroid() - o, inf});
        break;
      }
      case 2: {
        const glm::vec3 o = outside();
        rays.push_back({o, 0.0f, vertex(pick(rng), axis(rng)) - o, inf});
        break;
      }
      case 3: {  // one or two zero components, from inside
        glm::vec3 d = direction();
        d[axis(rng)] = zero;
        if (fraction(rng) < 0.3f) d[axis(rng)] = zero;
        if (d == glm::vec3(0.0f)) d.x = 1.0f;
        rays.push_back({inside(), 0.0f, d, inf});
        break;
      }
      case 4: {  // one zero component, at a target it shares that coordinate with
        glm::vec3 d = direction();
        d[axis(rng)] = zero;
        if (d == glm::vec3(0.0f)) d.x = 1.0f;
        d = glm::normalize(d);
        rays.push_back({centroid() - radius * d, 0.0f, d, inf});
        break;
      }
      case 5: {  // axis-aligned, either sign, the other components +0 or -0
        glm::vec3 d(zero);
        d[axis(rng)] = unit(rng) < 0.0f ? -1.0f : 1.0f;
        rays.push_back({centroid() - radius * d, 0.0f, d, inf});
        break;
      }
      case 6: {  // on a triangle's bounding plane, parallel to it: NaN slabs
        const std::size_t t = pick(rng);
        const int a = axis(rng);
        const glm::vec3 lo = glm::min(glm::min(vertex(t, 0), vertex(t, 1)), vertex(t, 2));
        const glm::vec3 hi = glm::max(glm::max(vertex(t, 0), vertex(t, 1)), vertex(t, 2));
        glm::vec3 o = lo + (hi - lo) * glm::vec3(fraction(rng), fraction(rng), fraction(rng));
        o[a] = fraction(rng) < 0.5f ? lo[a] : hi[a];
        glm::vec3 d = direction();
        d[a] = 0.0f;
        if (d == glm::vec3(0.0f)) d[(a + 1) % 3] = 1.0f;
        o -= d * (radius * fraction(rng));
        rays.push_back({o, 0.0f, d, inf});
        break;
      }
      case 7: {  // a window around a target, from inside
        const glm::vec3 o = inside();
        rays.push_back({o, 0.5f * fraction(rng), centroid() - o, 0.5f + fraction(rng)});
        break;
      }
      case 8: {  // a window around a target, from outside
        const glm::vec3 o = outside();
        rays.push_back({o, 0.3f + 0.6f * fraction(rng), centroid() - o, 1.0f + fraction(rng)});
        break;
      }
      default: {  // secondary-like: from a triangle point, tmin just above 0
        const std::size_t t = pick(rng);
        float w1 = fraction(rng), w2 = fraction(rng);
        if (w1 + w2 > 1.0f) w1 = 1.0f - w1, w2 = 1.0f - w2;
        const glm::vec3 p = vertex(t, 0) + w1 * (vertex(t, 1) - vertex(t, 0)) + w2 * (vertex(t, 2) - vertex(t, 0));
        rays.push_back({p, 1e-4f * radius, direction(), inf});
        break;
      }
    }
  }
  return rays;
}

}  // namespace subcull::test
