// render_test_support.h: the render tests' fixture (the GPU tests' one), small analytic
// scenes and image statistics.
#pragma once
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bvh/bvh.h"
#include "common/error.h"
#include "cull/culling.h"
#include "gpu/gpu_test_support.h"
#include "gpu/vulkan_context.h"
#include "io/image_io.h"
#include "render/camera_rays.h"
#include "render/cpu_render.h"
#include "render/gpu_render.h"
#include "scene/scene.h"
#include "test_support.h"

namespace subcull::test {

// The GPU tests' validated context and fixture (skip without a device; no validation
// error or warning after a test).
using RenderGpuTest = GpuTest;
inline gpu::VulkanContext* render_context(std::string* why_missing = nullptr) {
  return gpu_context(why_missing);
}

inline std::string read_file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline std::uint32_t add_vertex(Scene& s, glm::vec3 p) {
  s.positions.push_back(p);
  return static_cast<std::uint32_t>(s.positions.size() - 1);
}

inline void add_triangle(Scene& s, std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t material) {
  s.triangles.push_back({a, b, c});
  s.material_ids.push_back(material);
  s.source_index.push_back(static_cast<std::uint32_t>(s.source_index.size()));
}

// A UV sphere (a convex polyhedron) of one material.
inline void add_sphere(Scene& s, glm::vec3 center, float radius, std::uint32_t material, int stacks = 24,
                       int slices = 48) {
  const float pi = 3.14159265358979f;
  const std::uint32_t top = add_vertex(s, center + glm::vec3(0, radius, 0));
  const std::uint32_t ring0 = static_cast<std::uint32_t>(s.positions.size());
  for (int i = 1; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      const float theta = pi * float(i) / float(stacks), phi = 2.0f * pi * float(j) / float(slices);
      add_vertex(s, center + radius * glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                                std::sin(theta) * std::sin(phi)));
    }
  const std::uint32_t bottom = add_vertex(s, center - glm::vec3(0, radius, 0));
  auto ring = [&](int i, int j) { return ring0 + static_cast<std::uint32_t>(i * slices + j % slices); };
  for (int j = 0; j < slices; ++j) add_triangle(s, top, ring(0, j + 1), ring(0, j), material);
  for (int i = 0; i + 2 < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      add_triangle(s, ring(i, j), ring(i + 1, j + 1), ring(i + 1, j), material);
      add_triangle(s, ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), material);
    }
  for (int j = 0; j < slices; ++j) add_triangle(s, ring(stacks - 2, j), ring(stacks - 2, j + 1), bottom, material);
}

// A closed axis-aligned box [-h, h]^3 of 12 triangles with shared vertices.
inline void add_box(Scene& s, float h, std::uint32_t material) {
  std::uint32_t v[8];
  for (int i = 0; i < 8; ++i) v[i] = add_vertex(s, {i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h});
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    add_triangle(s, v[f[0]], v[f[1]], v[f[2]], material);
    add_triangle(s, v[f[0]], v[f[2]], v[f[3]], material);
  }
}

inline Camera look_at(glm::vec3 position, glm::vec3 target, float yfov) {
  Camera c;
  c.position = position;
  c.target = target;
  c.yfov = yfov;
  return c;
}

struct ChannelStats {
  double mean[3] = {0, 0, 0};
  double stddev[3] = {0, 0, 0};  // of one pixel
  std::size_t count = 0;
};

// Mean and standard deviation per channel over the pixels where `use` is true (all
// when empty).
inline ChannelStats channel_stats(const Image& image, const std::vector<bool>& use = {}) {
  ChannelStats st;
  double sum[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
  for (std::size_t i = 0; i < image.pixels.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    ++st.count;
    for (int c = 0; c < 3; ++c) {
      sum[c] += image.pixels[i][c];
      sq[c] += double(image.pixels[i][c]) * image.pixels[i][c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    const double n = double(std::max<std::size_t>(st.count, 1));
    st.mean[c] = sum[c] / n;
    st.stddev[c] = std::sqrt(std::max(0.0, sq[c] / n - st.mean[c] * st.mean[c]) * n / std::max(1.0, n - 1.0));
  }
  return st;
}

// True when both images have the same size and the same bits in every channel.
inline bool bit_identical(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)) == 0;
}

}  // namespace subcull::test
