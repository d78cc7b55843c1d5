// procedural.cpp: the built-in "default" scene, a ball of fur over a ground plane.
//
// Deterministic for a seed on a given build: it uses the PCG32 generator of pcg32.h, not
// the std distributions (whose output differs between standard libraries).
#include <cmath>

#include "scene/pcg32.h"
#include "scene/scene_internal.h"

namespace subcull {
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kBallRadius = 1.0f;
constexpr float kGroundY = -1.0f;
constexpr int kSphereStacks = 32;  // 32 x 32: 1984 triangles
constexpr int kSphereSlices = 32;

using scene_detail::Pcg32;

std::uint32_t vertex_count(const Scene& scene) {
  return static_cast<std::uint32_t>(scene.positions.size());
}

void add_triangle(Scene& scene, std::uint32_t a, std::uint32_t b, std::uint32_t c,
                  std::uint32_t material) {
  scene.triangles.push_back(glm::uvec3(a, b, c));
  scene.material_ids.push_back(material);
}

// A UV sphere, triangles wound outward.
void add_sphere(Scene& scene, glm::vec3 center, float radius, std::uint32_t material) {
  const std::uint32_t top = vertex_count(scene);
  scene.positions.push_back(center + glm::vec3(0.0f, radius, 0.0f));
  const std::uint32_t first_ring = vertex_count(scene);
  for (int i = 1; i < kSphereStacks; ++i) {
    const float theta = kPi * static_cast<float>(i) / kSphereStacks;
    for (int j = 0; j < kSphereSlices; ++j) {
      const float phi = 2.0f * kPi * static_cast<float>(j) / kSphereSlices;
      scene.positions.push_back(center + radius * glm::vec3(std::sin(theta) * std::cos(phi),
                                                             std::cos(theta),
                                                             std::sin(theta) * std::sin(phi)));
    }
  }
  const std::uint32_t bottom = vertex_count(scene);
  scene.positions.push_back(center - glm::vec3(0.0f, radius, 0.0f));

  auto ring = [&](int i, int j) {
    return first_ring + static_cast<std::uint32_t>(i * kSphereSlices + j % kSphereSlices);
  };
  for (int j = 0; j < kSphereSlices; ++j) {
    add_triangle(scene, top, ring(0, j + 1), ring(0, j), material);
  }
  for (int i = 0; i + 1 < kSphereStacks - 1; ++i) {
    for (int j = 0; j < kSphereSlices; ++j) {
      add_triangle(scene, ring(i, j), ring(i + 1, j + 1), ring(i + 1, j), material);
      add_triangle(scene, ring(i, j), ring(i, j + 1), ring(i + 1, j + 1), material);
    }
  }
  const int last = kSphereStacks - 2;
  for (int j = 0; j < kSphereSlices; ++j) {
    add_triangle(scene, ring(last, j), ring(last, j + 1), bottom, material);
  }
}

// A horizontal quad at height y, facing up or down.
void add_quad(Scene& scene, float y, float half_size, bool facing_up, std::uint32_t material) {
  const std::uint32_t a = vertex_count(scene);
  const float s = half_size;
  scene.positions.push_back({-s, y, -s});
  scene.positions.push_back({-s, y, s});
  scene.positions.push_back({s, y, s});
  scene.positions.push_back({s, y, -s});
  if (facing_up) {
    add_triangle(scene, a, a + 1, a + 2, material);
    add_triangle(scene, a, a + 2, a + 3, material);
  } else {
    add_triangle(scene, a, a + 2, a + 1, material);
    add_triangle(scene, a, a + 3, a + 2, material);
  }
}

glm::vec3 any_perpendicular(glm::vec3 v) {
  const glm::vec3 axis = std::abs(v.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  return glm::normalize(glm::cross(v, axis));
}

// One strand: a ribbon of `segments` quads (2 triangles each) from a root on the ball,
// tilted away from the normal, drooping under gravity and curling sideways. The path is
// kept outside the ball and above the ground, and every quad has a non-zero area.
void add_strand(Scene& scene, Pcg32& rng, std::uint32_t segments, std::uint32_t material) {
  // Root: uniform on the sphere, but not on the bottom cap where the ball rests.
  glm::vec3 normal;
  do {
    const float y = 1.0f - 2.0f * rng.uniform();
    const float phi = 2.0f * kPi * rng.uniform();
    const float r = std::sqrt(std::max(0.0f, 1.0f - y * y));
    normal = glm::vec3(r * std::cos(phi), y, r * std::sin(phi));
  } while (normal.y < -0.6f);

  const glm::vec3 t1 = any_perpendicular(normal);
  const glm::vec3 t2 = glm::cross(normal, t1);
  const float tilt = 0.35f + 0.5f * rng.uniform();  // 20..49 degrees from the normal
  const float azimuth = 2.0f * kPi * rng.uniform();
  const glm::vec3 tangent = std::cos(azimuth) * t1 + std::sin(azimuth) * t2;
  glm::vec3 dir = glm::normalize(std::cos(tilt) * normal + std::sin(tilt) * tangent);
  const float length = kBallRadius * (0.6f + 0.4f * rng.uniform());
  const float step = length / static_cast<float>(segments);
  const float droop = 0.06f + 0.08f * rng.uniform();
  const float curl = 0.3f * (rng.uniform() - 0.5f);
  const float half_width = 0.0015f * kBallRadius;  // width 0.3% of the radius

  glm::vec3 p = normal * kBallRadius;
  glm::vec3 side = glm::normalize(glm::cross(dir, normal));  // tilt keeps this well-defined
  const std::uint32_t base = vertex_count(scene);
  for (std::uint32_t i = 0; i <= segments; ++i) {
    const float along = static_cast<float>(i) / static_cast<float>(segments);
    const float h = half_width * (1.0f - 0.6f * along);  // tapered towards the tip
    scene.positions.push_back(p - h * side);
    scene.positions.push_back(p + h * side);
    if (i == segments) break;

    p += dir * step;
    // Bend for the next segment, then keep it out of the ball and above the ground.
    dir = glm::normalize(dir + droop * glm::vec3(0, -1, 0) + curl * side);
    const glm::vec3 out = glm::normalize(p);
    if (glm::length(p + dir * step) < kBallRadius * 1.001f) {
      dir = glm::normalize(dir - glm::dot(dir, out) * out + 0.05f * out);
    }
    if (p.y + dir.y * step < kGroundY + 0.002f) {
      dir.y = std::max(dir.y, 0.0f);
      dir = glm::length(dir) > 1e-3f ? glm::normalize(dir) : any_perpendicular(glm::vec3(0, 1, 0));
    }
    // Carry the ribbon's side along, perpendicular to the new direction.
    side -= glm::dot(side, dir) * dir;
    side = glm::length(side) > 1e-4f ? glm::normalize(side) : any_perpendicular(dir);
  }
  for (std::uint32_t i = 0; i < segments; ++i) {
    const std::uint32_t l0 = base + 2 * i, r0 = l0 + 1, l1 = l0 + 2, r1 = l0 + 3;
    add_triangle(scene, l0, r0, l1, material);
    add_triangle(scene, r0, r1, l1, material);
  }
}

}  // namespace

Scene make_default_scene(const ProceduralOptions& options) {
  Scene scene;
  scene.source = "default";

  Material skin;
  skin.base_color = {0.45f, 0.30f, 0.20f};
  skin.roughness = 0.8f;
  Material fur;
  fur.base_color = {0.85f, 0.60f, 0.35f};
  fur.roughness = 0.5f;
  Material ground;
  ground.base_color = {0.60f, 0.60f, 0.60f};
  ground.roughness = 0.9f;
  Material light;
  light.base_color = glm::vec3(0.0f);
  light.emission = glm::vec3(10.0f);
  scene.materials = {skin, fur, ground, light};
  const std::uint32_t kSkin = 0, kFur = 1, kGround = 2, kLight = 3;

  const std::uint32_t segments = options.segments_per_strand;
  const std::uint32_t strands = segments > 0 ? options.strands : 0;
  const std::size_t strand_vertices = std::size_t(strands) * 2 * (segments + 1);
  const std::size_t strand_triangles = std::size_t(strands) * 2 * segments;
  scene.positions.reserve(strand_vertices + 2000);
  scene.triangles.reserve(strand_triangles + 2000);
  scene.material_ids.reserve(strand_triangles + 2000);

  add_sphere(scene, glm::vec3(0.0f), kBallRadius, kSkin);
  Pcg32 rng(options.seed);
  for (std::uint32_t s = 0; s < strands; ++s) add_strand(scene, rng, segments, kFur);
  add_quad(scene, kGroundY, 20.0f, /*facing_up=*/true, kGround);
  add_quad(scene, 4.0f, 1.0f, /*facing_up=*/false, kLight);

  scene.environment = {0.30f, 0.35f, 0.45f};
  Camera camera;
  camera.position = {0.0f, 0.9f, 5.2f};
  camera.target = {0.0f, 0.1f, 0.0f};
  camera.yfov = 0.8f;
  scene.camera = camera;

  // Nothing here should be dropped; the shared step still fills source_index.
  scene_detail::sanitize(scene, "default", LoadOptions{});
  return scene;
}

}  // namespace subcull
