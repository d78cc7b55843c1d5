// test_scenes.h: small synthetic scenes for the BVH and traversal tests.
#pragma once
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <map>
#include <random>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"

namespace subcull::test {

// A shared scene loaded once per test process, without its warnings.
inline const Scene& shared_scene_cached(const std::filesystem::path& path) {
  static std::map<std::filesystem::path, Scene> cache;
  auto it = cache.find(path);
  if (it == cache.end()) {
    LoadOptions quiet;
    quiet.warn = [](const std::string&) {};
    it = cache.emplace(path, load_scene(path, quiet)).first;
  }
  return it->second;
}

inline void add_triangle(Scene& scene, const glm::vec3& a, const glm::vec3& b, const glm::vec3& c,
                         std::uint32_t material = 0) {
  const auto base = static_cast<std::uint32_t>(scene.positions.size());
  scene.positions.insert(scene.positions.end(), {a, b, c});
  scene.triangles.push_back({base, base + 1, base + 2});
  scene.material_ids.push_back(material);
}

// Triangles of sizes spread over four orders of magnitude in [-10, 10]^3.
inline Scene random_triangles(std::uint32_t count, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-10.0f, 10.0f), unit(-1.0f, 1.0f), log_size(-3.0f, 1.0f);
  Scene scene;
  scene.source = "random";
  for (std::uint32_t i = 0; i < count; ++i) {
    const glm::vec3 c(pos(rng), pos(rng), pos(rng));
    const float s = std::pow(10.0f, log_size(rng));
    auto vertex = [&] { return c + s * glm::vec3(unit(rng), unit(rng), unit(rng)); };
    const glm::vec3 a = vertex(), b = vertex(), d = vertex();
    add_triangle(scene, a, b, d, i % 3);
  }
  return scene;
}

// Distinct triangles whose bounds all have the same centre: the binning cannot split them.
inline void add_coincident_cluster(Scene& scene, std::uint32_t count, const glm::vec3& centre,
                                   std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> half(0.5f, 2.0f);
  for (std::uint32_t i = 0; i < count; ++i) {
    // Powers of two keep centre +- h exact, so the bounds' centre is exactly `centre`.
    const float hx = std::exp2(std::round(half(rng))), hy = std::exp2(std::round(half(rng)));
    const float hz = std::exp2(std::round(half(rng)));
    add_triangle(scene, centre + glm::vec3(-hx, -hy, -hz), centre + glm::vec3(hx, -hy, hz),
                 centre + glm::vec3(0.0f, hy, 0.0f));
  }
}

// A unit icosphere, subdivided `levels` times, with shared vertices: a closed mesh.
inline Scene icosphere(std::uint32_t levels) {
  const float p = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<glm::vec3> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                              {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  std::vector<glm::uvec3> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (glm::vec3& x : v) x = glm::normalize(x);
  for (std::uint32_t l = 0; l < levels; ++l) {
    std::vector<glm::uvec3> next;
    std::map<std::uint64_t, std::uint32_t> midpoints;  // edge -> its new vertex
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const std::uint64_t key = (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
      auto [it, added] = midpoints.try_emplace(key, static_cast<std::uint32_t>(v.size()));
      if (added) v.push_back(glm::normalize(v[a] + v[b]));
      return it->second;
    };
    for (const glm::uvec3& t : f) {
      const std::uint32_t ab = midpoint(t.x, t.y), bc = midpoint(t.y, t.z), ca = midpoint(t.z, t.x);
      next.insert(next.end(), {{t.x, ab, ca}, {t.y, bc, ab}, {t.z, ca, bc}, {ab, bc, ca}});
    }
    f = std::move(next);
  }
  Scene scene;
  scene.source = "icosphere";
  scene.positions = std::move(v);
  scene.triangles = std::move(f);
  scene.material_ids.assign(scene.triangles.size(), 0);
  return scene;
}

// A planar (z = 0) grid of (n-1)^2 quads as triangles; interior vertices are jittered
// within the plane, so the triangles vary but the mesh stays flat and closed inside.
inline Scene flat_grid(std::uint32_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
  Scene scene;
  scene.source = "grid";
  for (std::uint32_t y = 0; y < n; ++y)
    for (std::uint32_t x = 0; x < n; ++x) {
      const bool border = x == 0 || y == 0 || x == n - 1 || y == n - 1;
      const float jx = border ? 0.0f : jitter(rng), jy = border ? 0.0f : jitter(rng);
      scene.positions.emplace_back(static_cast<float>(x) + jx, static_cast<float>(y) + jy, 0.0f);
    }
  for (std::uint32_t y = 0; y + 1 < n; ++y)
    for (std::uint32_t x = 0; x + 1 < n; ++x) {
      const std::uint32_t i = y * n + x;
      // Alternate the diagonal so vertices have different valences.
      if ((x + y) % 2 == 0) {
        scene.triangles.push_back({i, i + 1, i + n + 1});
        scene.triangles.push_back({i, i + n + 1, i + n});
      } else {
        scene.triangles.push_back({i, i + 1, i + n});
        scene.triangles.push_back({i + 1, i + n + 1, i + n});
      }
    }
  scene.material_ids.assign(scene.triangles.size(), 0);
  return scene;
}

}  // namespace subcull::test
