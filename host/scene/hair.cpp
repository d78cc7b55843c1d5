// hair.cpp: follow hairs, the width defaults and the tessellation of strands into
// ribbons or tubes.
#include "scene/hair.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/host_memory.h"
#include "scene/pcg32.h"
#include "scene/scene_internal.h"
#include "subcull_layout.h"

namespace subcull {
namespace {

constexpr float kPi = 3.14159265358979f;

glm::vec3 any_perpendicular(glm::vec3 v) {
  const glm::vec3 axis = std::abs(v.y) < 0.9f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  return glm::normalize(glm::cross(v, axis));
}

// Unit tangents of one strand: central differences inside, one-sided at the ends; a
// zero-length difference (coincident points) keeps the previous tangent.
void strand_tangents(const glm::vec3* p, std::uint32_t n, std::vector<glm::vec3>& tangents) {
  tangents.resize(n);
  glm::vec3 last(0.0f, 1.0f, 0.0f);
  // The first non-zero segment gives the root a direction even when it is doubled.
  for (std::uint32_t i = 0; i + 1 < n; ++i) {
    const glm::vec3 d = p[i + 1] - p[i];
    if (glm::dot(d, d) > 0.0f) {
      last = glm::normalize(d);
      break;
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const glm::vec3 d = p[std::min(i + 1, n - 1)] - p[i > 0 ? i - 1 : 0];
    const float len = glm::length(d);
    if (len > 0.0f && std::isfinite(len)) last = d / len;
    tangents[i] = last;
  }
}

// A unit vector perpendicular to t, close to `preferred` (projected), else close to
// `fallback`, else any.
glm::vec3 perpendicular_towards(glm::vec3 t, glm::vec3 preferred, glm::vec3 fallback) {
  for (const glm::vec3& v : {preferred, fallback}) {
    const glm::vec3 q = v - glm::dot(v, t) * t;
    const float len = glm::length(q);
    if (len > 1e-6f * std::max(glm::length(v), 1e-30f) && std::isfinite(len)) return q / len;
  }
  return any_perpendicular(t);
}

std::uint32_t vertex_index(const Scene& scene) {
  return static_cast<std::uint32_t>(scene.positions.size());
}

void check_hair_options(const HairOptions& o, const std::string& name) {
  auto bad = [&](const std::string& what) { scene_detail::fail(name, "hair option " + what); };
  if (!(o.width >= 0.0f) || !std::isfinite(o.width)) bad("width must be >= 0");
  if (o.sides < 3 || o.sides > 64) bad("sides must be 3..64");
  if (o.follow > 10000) bad("follow must be at most 10000");
  if (!(o.follow_radius >= 0.0f) || !std::isfinite(o.follow_radius)) bad("follow_radius must be >= 0");
  if (!(o.tip_separation >= 0.0f) || !std::isfinite(o.tip_separation)) bad("tip_separation must be >= 0");
  if (!(o.jitter >= 0.0f) || !std::isfinite(o.jitter)) bad("jitter must be >= 0");
}

}  // namespace

void append_strands(Strands& strands, const Strands& more, const std::filesystem::path& file) {
  if (strands.points.empty()) {
    strands = more;
    return;
  }
  if (more.vertices_per_strand != strands.vertices_per_strand) {
    scene_detail::fail(file, std::to_string(more.vertices_per_strand) +
                                 " vertices per strand where the scene's other strands have " +
                                 std::to_string(strands.vertices_per_strand));
  }
  strands.points.insert(strands.points.end(), more.points.begin(), more.points.end());
}

float median_segment_length(const Strands& strands) {
  std::vector<float> lengths;
  lengths.reserve(strands.segment_count());
  for (std::size_t s = 0; s < strands.strand_count(); ++s) {
    const glm::vec3* p = strands.strand(s);
    for (std::uint32_t i = 0; i + 1 < strands.vertices_per_strand; ++i) {
      lengths.push_back(glm::length(p[i + 1] - p[i]));
    }
  }
  if (lengths.empty()) return 0.0f;
  const auto mid = lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2);
  std::nth_element(lengths.begin(), mid, lengths.end());
  return *mid;
}

float default_follow_radius(const Strands& strands) {
  const std::size_t count = strands.strand_count();
  if (count == 0) return 0.0f;
  // Nearest other root of every step-th root (at most ~512 of them): O(512 n).
  constexpr std::size_t kSamples = 512;
  const std::size_t step = std::max<std::size_t>(1, count / kSamples);
  std::vector<float> nearest;
  for (std::size_t s = 0; s < count; s += step) {
    const glm::vec3 root = strands.strand(s)[0];
    float best = std::numeric_limits<float>::infinity();
    for (std::size_t o = 0; o < count; ++o) {
      const glm::vec3 d = strands.strand(o)[0] - root;
      const float d2 = glm::dot(d, d);
      if (d2 > 0.0f) best = std::min(best, d2);
    }
    if (std::isfinite(best)) nearest.push_back(std::sqrt(best));
  }
  if (!nearest.empty()) {
    const auto mid = nearest.begin() + static_cast<std::ptrdiff_t>(nearest.size() / 2);
    std::nth_element(nearest.begin(), mid, nearest.end());
    return *mid;
  }
  // Every root in one place: a tenth of the median strand length.
  std::vector<float> lengths;
  for (std::size_t s = 0; s < count; ++s) {
    float length = 0.0f;
    const glm::vec3* p = strands.strand(s);
    for (std::uint32_t i = 0; i + 1 < strands.vertices_per_strand; ++i) length += glm::length(p[i + 1] - p[i]);
    lengths.push_back(length);
  }
  const auto mid = lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2);
  std::nth_element(lengths.begin(), mid, lengths.end());
  return 0.1f * *mid;
}

Strands add_follow_hairs(const Strands& guides, const HairOptions& options) {
  const std::uint32_t n = guides.vertices_per_strand;
  const std::uint32_t k = options.follow;
  if (k == 0 || n < 2 || guides.strand_count() == 0) return guides;
  const float radius = options.follow_radius > 0.0f ? options.follow_radius : default_follow_radius(guides);
  const float tip = options.tip_separation;
  const float jitter = options.jitter * radius;

  Strands out;
  out.vertices_per_strand = n;
  out.points.reserve(guides.points.size() * (std::size_t(k) + 1));
  std::vector<glm::vec3> tangents;
  for (std::size_t g = 0; g < guides.strand_count(); ++g) {
    const glm::vec3* p = guides.strand(g);
    out.points.insert(out.points.end(), p, p + n);
    strand_tangents(p, n, tangents);
    const glm::vec3 a = any_perpendicular(tangents[0]);
    const glm::vec3 b = glm::cross(tangents[0], a);
    // One stream per guide: a guide's follow hairs do not depend on the others.
    scene_detail::Pcg32 rng(options.seed, g);
    for (std::uint32_t f = 0; f < k; ++f) {
      // Uniform in the disc of `radius` around the root, perpendicular to its tangent.
      const float r = radius * std::sqrt(rng.uniform());
      const float phi = 2.0f * kPi * rng.uniform();
      const glm::vec3 offset = r * (std::cos(phi) * a + std::sin(phi) * b);
      for (std::uint32_t i = 0; i < n; ++i) {
        const float along = static_cast<float>(i) / static_cast<float>(n - 1);
        const glm::vec3 wobble(rng.symmetric(), rng.symmetric(), rng.symmetric());
        out.points.push_back(p[i] + offset * (1.0f + tip * along) + wobble * (jitter * along));
      }
    }
  }
  return out;
}

std::size_t hair_triangle_count(std::size_t strands, std::uint32_t vertices_per_strand,
                                const HairOptions& options) {
  if (vertices_per_strand < 2) return 0;
  const std::size_t per_segment = options.shape == HairOptions::Shape::tube ? 2 * std::size_t(options.sides) : 2;
  return strands * (std::size_t(options.follow) + 1) * (vertices_per_strand - 1) * per_segment;
}

float hair_width(const Strands& strands, const HairOptions& options) {
  return options.width > 0.0f ? options.width : 0.1f * median_segment_length(strands);
}

void tessellate_hair(const Strands& strands, float width, HairOptions::Shape shape,
                     std::uint32_t sides, glm::vec3 center, std::uint32_t material, Scene& scene) {
  const std::uint32_t n = strands.vertices_per_strand;
  const std::size_t count = strands.strand_count();
  if (n < 2 || count == 0) return;
  const float h = 0.5f * width;
  const bool tube = shape == HairOptions::Shape::tube;
  const std::uint32_t ring = tube ? sides : 2;
  const std::size_t triangles = count * (n - 1) * (tube ? 2 * std::size_t(sides) : 2);
  scene.positions.reserve(scene.positions.size() + count * n * ring);
  scene.triangles.reserve(scene.triangles.size() + triangles);
  scene.material_ids.insert(scene.material_ids.end(), triangles, material);

  std::vector<glm::vec3> tangents;
  std::vector<glm::vec2> circle(ring);
  for (std::uint32_t k = 0; k < ring; ++k) {
    const float angle = 2.0f * kPi * static_cast<float>(k) / static_cast<float>(ring);
    circle[k] = {std::cos(angle), std::sin(angle)};
  }
  for (std::size_t s = 0; s < count; ++s) {
    const glm::vec3* p = strands.strand(s);
    strand_tangents(p, n, tangents);
    const std::uint32_t base = vertex_index(scene);
    glm::vec3 side = any_perpendicular(tangents[0]);  // ribbon width / tube frame axis
    for (std::uint32_t i = 0; i < n; ++i) {
      const glm::vec3 t = tangents[i];
      if (tube) {
        // Parallel transport: the previous axis made perpendicular to this tangent.
        side = perpendicular_towards(t, side, any_perpendicular(t));
        const glm::vec3 other = glm::cross(t, side);
        for (std::uint32_t k = 0; k < ring; ++k) {
          glm::vec3 dir = circle[k].x * side + circle[k].y * other;
          dir /= glm::length(dir);  // exactly h from the strand, up to rounding
          scene.positions.push_back(p[i] + h * dir);
        }
      } else {
        // Width along cross(tangent, outward): the ribbon faces away from the centre.
        // Where the strand runs (nearly) straight outward, keep the previous side.
        const glm::vec3 outward = p[i] - center;
        const glm::vec3 c = glm::cross(t, outward);
        const float len = glm::length(c);
        side = len > 1e-3f * glm::length(outward) && std::isfinite(len)
                   ? c / len
                   : perpendicular_towards(t, side, any_perpendicular(t));
        scene.positions.push_back(p[i] - h * side);
        scene.positions.push_back(p[i] + h * side);
      }
    }
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
      const std::uint32_t row = base + i * ring, next = row + ring;
      if (tube) {
        for (std::uint32_t k = 0; k < ring; ++k) {
          const std::uint32_t k1 = (k + 1) % ring;
          scene.triangles.push_back({row + k, row + k1, next + k1});
          scene.triangles.push_back({row + k, next + k1, next + k});
        }
      } else {
        // l0 r0 l1, r0 r1 l1: normal along cross(side, tangent), away from the centre.
        scene.triangles.push_back({row, row + 1, next});
        scene.triangles.push_back({row + 1, next + 1, next});
      }
    }
  }
}

Scene make_strand_scene(const Strands& guides, const HairOptions& options, const std::string& name,
                        const LoadOptions& load_options) {
  check_hair_options(options, name);
  const std::size_t triangles =
      hair_triangle_count(guides.strand_count(), guides.vertices_per_strand, options);
  const std::uint32_t ring = options.shape == HairOptions::Shape::tube ? options.sides : 2;
  const std::size_t vertices =
      guides.points.size() * (std::size_t(options.follow) + 1) * ring;
  // Refused before tessellating, which takes seconds and gigabytes at this size: the
  // BVH layout addresses at most 2^27 - 1 triangles, indices are 32 bits.
  if (triangles > gpu::SC_LEAF_FIRST_MASK || vertices > std::numeric_limits<std::uint32_t>::max()) {
    scene_detail::fail(name, std::to_string(triangles) + " hair triangles are too many (the BVH layout holds at most " +
                                 std::to_string(gpu::SC_LEAF_FIRST_MASK) + ")");
  }
  // The arrays the tessellation fills: the follow hairs' points, the vertices, the
  // triangles and their material ids (the load's peak is 40 bytes per ribbon triangle
  // on ponytail-7m; this sum is 34).
  const std::size_t follow_points = guides.points.size() * (std::size_t(options.follow) + 1);
  check_host_memory(name, "tessellating " + std::to_string(triangles) + " hair triangles",
                    (follow_points + vertices) * sizeof(glm::vec3) +
                        triangles * (sizeof(glm::uvec3) + sizeof(std::uint32_t)));
  const float width = hair_width(guides, options);
  if (!(width > 0.0f) || !std::isfinite(width)) scene_detail::fail(name, "the strands have no length");

  Aabb box;
  for (const glm::vec3& p : guides.points) box.grow(p);

  Scene scene;
  scene.source = name;
  Material hair;
  hair.base_color = {0.55f, 0.38f, 0.22f};
  hair.roughness = 0.45f;
  scene.materials = {hair};
  const Strands all = add_follow_hairs(guides, options);
  tessellate_hair(all, width, options.shape, options.sides, box.center(), 0, scene);
  scene_detail::sanitize(scene, name, load_options);
  scene.environment = glm::vec3(1.0f);  // no lights of its own: a white sky
  return scene;
}

}  // namespace subcull
