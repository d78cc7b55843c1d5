// hair_procedural.cpp: the built-in hair scenes "hair-straight" and "hair-curly": a head
// with procedural strands over a ground plane under an area light.
#include <algorithm>
#include <cmath>

#include "scene/hair.h"
#include "scene/pcg32.h"
#include "scene/scene_internal.h"

namespace subcull {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kHeadRadius = 1.0f;
constexpr float kClearance = 1.01f;  // strands stay this far out (in head radii)
constexpr float kGroundY = -2.4f;
constexpr std::uint32_t kStraightStrands = 1500;  // x 15 segments x 2 = 45,000 triangles
constexpr std::uint32_t kStraightVertices = 16;
constexpr std::uint32_t kCurlyStrands = 800;      // x 31 segments x 2 = 49,600 triangles
constexpr std::uint32_t kCurlyVertices = 32;

glm::vec3 any_perpendicular(glm::vec3 v) {
  const glm::vec3 axis = std::abs(v.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  return glm::normalize(glm::cross(v, axis));
}

// A root on the scalp: the upper head, minus the face (front, below the hairline).
glm::vec3 scalp_point(scene_detail::Pcg32& rng) {
  for (;;) {
    const float y = 1.0f - 1.15f * rng.uniform();  // down to slightly below the equator
    const float phi = 2.0f * kPi * rng.uniform();
    const float r = std::sqrt(std::max(0.0f, 1.0f - y * y));
    const glm::vec3 n(r * std::cos(phi), y, r * std::sin(phi));
    if (n.z > 0.45f && n.y < 0.55f) continue;  // the face
    return n;
  }
}

// The path of a strand falling from `root` under gravity, `n` points over `length`,
// pushed out of the head and kept above the ground.
void fall_path(glm::vec3 root, float length, float stiffness, std::uint32_t n, glm::vec3* out) {
  const float step = length / static_cast<float>(n - 1);
  glm::vec3 p = root * kHeadRadius;
  glm::vec3 dir = glm::normalize(root + glm::vec3(0.0f, -0.6f, 0.0f));  // combed down a little
  for (std::uint32_t i = 0; i < n; ++i) {
    out[i] = p;
    // Gravity bends the direction down, less near the root (the hair's stiffness).
    dir = glm::normalize(dir + glm::vec3(0.0f, -1.0f / stiffness, 0.0f));
    glm::vec3 next = p + dir * step;
    const float d = glm::length(next);
    if (d < kClearance * kHeadRadius) {
      // Slide along the head: keep the step's length, outside the clearance sphere.
      next = next / d * (kClearance * kHeadRadius);
      dir = glm::normalize(next - p);
      next = p + dir * step;
    }
    next.y = std::max(next.y, kGroundY + 0.05f);
    p = next;
  }
}

}  // namespace

Strands make_procedural_strands(HairStyle style, std::uint32_t strands, std::uint32_t seed) {
  const bool curly = style == HairStyle::curly;
  const std::uint32_t n = curly ? kCurlyVertices : kStraightVertices;
  Strands out;
  out.vertices_per_strand = n;
  out.points.resize(std::size_t(strands) * n);
  scene_detail::Pcg32 rng(seed, curly ? 2 : 1);
  std::vector<glm::vec3> path(n);
  for (std::uint32_t s = 0; s < strands; ++s) {
    const glm::vec3 root = scalp_point(rng);
    glm::vec3* p = out.points.data() + std::size_t(s) * n;
    if (!curly) {
      const float length = 1.3f + 0.6f * rng.uniform();
      fall_path(root, length, 2.5f + 2.0f * rng.uniform(), n, p);
      continue;
    }
    // Curly: a helix around a shorter falling path; its radius grows from 0 at the root
    // over the first fifth of the strand, so the strand starts on the scalp.
    const float length = 0.9f + 0.5f * rng.uniform();
    fall_path(root, length, 2.0f + 2.0f * rng.uniform(), n, path.data());
    const float curl_radius = 0.05f + 0.04f * rng.uniform();
    const float turns = 3.0f + 2.0f * rng.uniform();
    const float phase = 2.0f * kPi * rng.uniform();
    glm::vec3 axis = any_perpendicular(glm::normalize(path[1] - path[0]));
    for (std::uint32_t i = 0; i < n; ++i) {
      const glm::vec3 t = glm::normalize(path[std::min(i + 1, n - 1)] - path[i > 0 ? i - 1 : 0]);
      // Parallel transport of the helix frame along the path.
      axis -= glm::dot(axis, t) * t;
      axis = glm::length(axis) > 1e-4f ? glm::normalize(axis) : any_perpendicular(t);
      const glm::vec3 other = glm::cross(t, axis);
      const float along = static_cast<float>(i) / static_cast<float>(n - 1);
      const float r = curl_radius * std::min(1.0f, along * 5.0f);
      const float angle = phase + 2.0f * kPi * turns * along;
      glm::vec3 q = path[i] + r * (std::cos(angle) * axis + std::sin(angle) * other);
      const float d = glm::length(q);
      if (i > 0 && d < kClearance * kHeadRadius) q = q / d * (kClearance * kHeadRadius);
      q.y = std::max(q.y, kGroundY + 0.02f);
      p[i] = q;
    }
  }
  return out;
}

namespace {

std::uint32_t add_material(Scene& scene, glm::vec3 color, float roughness, glm::vec3 emission = {}) {
  Material m;
  m.base_color = color;
  m.roughness = roughness;
  m.emission = emission;
  scene.materials.push_back(m);
  return static_cast<std::uint32_t>(scene.materials.size() - 1);
}

// A UV sphere (24 x 32), triangles wound outward.
void add_head(Scene& scene, std::uint32_t material) {
  constexpr int kStacks = 24, kSlices = 32;
  const auto base = static_cast<std::uint32_t>(scene.positions.size());
  for (int i = 0; i <= kStacks; ++i) {
    const float theta = kPi * static_cast<float>(i) / kStacks;
    for (int j = 0; j < kSlices; ++j) {
      const float phi = 2.0f * kPi * static_cast<float>(j) / kSlices;
      scene.positions.push_back(kHeadRadius * glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                                        std::sin(theta) * std::sin(phi)));
    }
  }
  auto at = [&](int i, int j) { return base + static_cast<std::uint32_t>(i * kSlices + j % kSlices); };
  for (int i = 0; i < kStacks; ++i) {
    for (int j = 0; j < kSlices; ++j) {
      // The poles' rings collapse to a point: skip the zero-area triangle there.
      if (i > 0) scene.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      if (i + 1 < kStacks) scene.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  }
  scene.material_ids.resize(scene.triangles.size(), material);
}

void add_horizontal_quad(Scene& scene, float y, float half, bool up, std::uint32_t material) {
  const auto a = static_cast<std::uint32_t>(scene.positions.size());
  scene.positions.insert(scene.positions.end(), {{-half, y, -half}, {-half, y, half}, {half, y, half}, {half, y, -half}});
  if (up) {
    scene.triangles.insert(scene.triangles.end(), {glm::uvec3(a, a + 1, a + 2), glm::uvec3(a, a + 2, a + 3)});
  } else {
    scene.triangles.insert(scene.triangles.end(), {glm::uvec3(a, a + 2, a + 1), glm::uvec3(a, a + 3, a + 2)});
  }
  scene.material_ids.insert(scene.material_ids.end(), {material, material});
}

}  // namespace

Scene make_hair_scene(HairStyle style, const HairOptions& options) {
  const bool curly = style == HairStyle::curly;
  const std::string name = curly ? "hair-curly" : "hair-straight";
  const Strands guides =
      make_procedural_strands(style, curly ? kCurlyStrands : kStraightStrands, options.seed);
  // The hair itself goes through the same checks and tessellation as a .tfx file.
  Scene hair = make_strand_scene(guides, options, name);

  Scene scene;
  scene.source = name;
  const std::uint32_t skin = add_material(scene, {0.62f, 0.45f, 0.36f}, 0.7f);
  add_head(scene, skin);
  // Hair first in the materials (make_strand_scene's), so shift its ids past the head's.
  const auto hair_material = add_material(scene, curly ? glm::vec3(0.25f, 0.13f, 0.07f) : glm::vec3(0.75f, 0.58f, 0.32f),
                                          hair.materials[0].roughness);
  const auto offset = static_cast<std::uint32_t>(scene.positions.size());
  scene.positions.insert(scene.positions.end(), hair.positions.begin(), hair.positions.end());
  for (const glm::uvec3& t : hair.triangles) scene.triangles.push_back(t + glm::uvec3(offset));
  scene.material_ids.resize(scene.triangles.size(), hair_material);
  add_horizontal_quad(scene, kGroundY, 20.0f, /*up=*/true, add_material(scene, glm::vec3(0.6f), 0.9f));
  add_horizontal_quad(scene, 4.0f, 1.5f, /*up=*/false, add_material(scene, glm::vec3(0.0f), 1.0f, glm::vec3(6.0f)));

  scene.environment = {0.30f, 0.35f, 0.45f};
  Camera camera;
  camera.position = {0.0f, 0.4f, 6.0f};
  camera.target = {0.0f, -0.6f, 0.0f};
  camera.yfov = 0.8f;
  scene.camera = camera;
  scene_detail::sanitize(scene, name, LoadOptions{});
  return scene;
}

bool is_builtin_scene(const std::string& name) {
  return name == "default" || name == "hair-straight" || name == "hair-curly";
}

Scene make_builtin_scene(const std::string& name, const HairOptions& hair) {
  if (name == "default") return make_default_scene();
  if (name == "hair-straight") return make_hair_scene(HairStyle::straight, hair);
  if (name == "hair-curly") return make_hair_scene(HairStyle::curly, hair);
  scene_detail::fail(name, "unknown built-in scene");
}

}  // namespace subcull
