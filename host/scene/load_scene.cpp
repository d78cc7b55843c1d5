// load_scene.cpp: dispatch by file extension, the sanitize step every loader shares,
// Scene::bounds() and fit_camera().
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <system_error>
#include <vector>

#include "common/host_memory.h"
#include "scene/hair.h"
#include "scene/manifest.h"
#include "scene/scene_internal.h"

namespace subcull {
namespace scene_detail {

void fail(const std::filesystem::path& file, const std::string& problem) {
  // Collapse every run of line breaks (and the spaces around them) into "; ".
  std::string line;
  bool pending_break = false;
  for (char c : problem) {
    if (c == '\n' || c == '\r') {
      pending_break = true;
      continue;
    }
    if (pending_break) {
      if (c == ' ' || c == '\t') continue;
      while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.pop_back();
      if (!line.empty()) line += "; ";
      pending_break = false;
    }
    line += c;
  }
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  // Third-party texts can quote whole data URIs; keep the line readable.
  constexpr std::size_t kMaxLength = 300;
  if (line.size() > kMaxLength) line = line.substr(0, kMaxLength) + "...";
  throw InputError(display_name(file) + ": " + line);
}

void warn(const LoadOptions& options, const std::filesystem::path& file,
          const std::string& message) {
  const std::string line = display_name(file) + ": " + message;
  if (options.warn) {
    options.warn(line);
  } else {
    std::cerr << "warning: " << line << "\n";
  }
}

std::uint32_t DefaultMaterial::id(Scene& scene) {
  if (!id_) {
    id_ = static_cast<std::uint32_t>(scene.materials.size());
    scene.materials.push_back(Material{});
  }
  return *id_;
}

namespace {

bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Non-finite material values (a hostile file) fall back to the defaults; colors are
// kept in [0, 1], emission in [0, kMaxRadiance]. True when the emission was clamped to
// kMaxRadiance (beyond it the image's float sums could overflow).
bool sanitize_material(Material& m) {
  const Material defaults;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(m.base_color[i])) m.base_color[i] = defaults.base_color[i];
    if (!std::isfinite(m.emission[i])) m.emission[i] = defaults.emission[i];
  }
  m.base_color = glm::clamp(m.base_color, 0.0f, 1.0f);
  const bool too_bright = std::max({m.emission.x, m.emission.y, m.emission.z}) > kMaxRadiance;
  m.emission = glm::clamp(m.emission, 0.0f, kMaxRadiance);
  if (!std::isfinite(m.metallic)) m.metallic = defaults.metallic;
  if (!std::isfinite(m.roughness)) m.roughness = defaults.roughness;
  m.metallic = std::clamp(m.metallic, 0.0f, 1.0f);
  m.roughness = std::clamp(m.roughness, 0.0f, 1.0f);
  return too_bright;
}

// A vertex far out (often a corrupt one) makes float spacing there coarser than the
// scene's triangles: the traversal's rounding guards then widen every box a ray from
// that far reaches, and such rays test nearly everything. Warn when the spacing at the
// largest coordinate exceeds the median triangle's longest edge (sampled).
void warn_if_beyond_float_precision(const Scene& scene, float max_coordinate,
                                    const std::filesystem::path& file, const LoadOptions& options) {
  const float spacing = max_coordinate - std::nextafter(max_coordinate, 0.0f);
  constexpr std::size_t kSamples = 4096;
  const std::size_t stride = std::max<std::size_t>(1, scene.triangles.size() / kSamples);
  std::vector<float> edges;
  for (std::size_t i = 0; i < scene.triangles.size(); i += stride) {
    const glm::uvec3 t = scene.triangles[i];
    const glm::vec3 a = scene.positions[t.x], b = scene.positions[t.y], c = scene.positions[t.z];
    edges.push_back(std::max(glm::length(b - a), std::max(glm::length(c - b), glm::length(a - c))));
  }
  const auto median = edges.begin() + static_cast<std::ptrdiff_t>(edges.size() / 2);
  std::nth_element(edges.begin(), median, edges.end());
  if (!(spacing > *median)) return;
  char text[256];
  std::snprintf(text, sizeof text,
                "coordinates reach %.3g, where float spacing (%.3g) exceeds the median triangle (%.3g); "
                "a corrupt vertex? rays from that far test nearly every box",
                double(max_coordinate), double(spacing), double(*median));
  warn(options, file, text);
}

std::string lowercase(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

void sanitize(Scene& scene, const std::filesystem::path& file, const LoadOptions& options) {
  const std::size_t count = scene.triangles.size();
  if (count == 0) fail(file, "no triangles (empty scene)");
  if (count > std::numeric_limits<std::uint32_t>::max()) fail(file, "too many triangles");
  if (scene.material_ids.size() != count) fail(file, "internal error: material ids out of step");

  std::size_t non_finite = 0;
  std::size_t degenerate = 0;
  std::size_t kept = 0;
  scene.source_index.clear();
  scene.source_index.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    const glm::uvec3 t = scene.triangles[i];
    // The loaders check indices against their own vertex counts; this guards the
    // flat arrays themselves.
    if (t.x >= scene.positions.size() || t.y >= scene.positions.size() ||
        t.z >= scene.positions.size()) {
      fail(file, "vertex index out of range");
    }
    if (scene.material_ids[i] >= scene.materials.size()) {
      fail(file, "material index out of range");
    }
    const glm::vec3 a = scene.positions[t.x];
    const glm::vec3 b = scene.positions[t.y];
    const glm::vec3 c = scene.positions[t.z];
    if (!finite(a) || !finite(b) || !finite(c)) {
      ++non_finite;
      continue;
    }
    // Also catches edges that overflow (triangle_normal() would divide 0 by 0 there).
    if (zero_area(a, b, c)) {
      ++degenerate;
      continue;
    }
    scene.triangles[kept] = t;
    scene.material_ids[kept] = scene.material_ids[i];
    scene.source_index.push_back(static_cast<std::uint32_t>(i));
    ++kept;
  }
  scene.triangles.resize(kept);
  scene.material_ids.resize(kept);
  scene.dropped_triangles = non_finite + degenerate;

  if (non_finite > 0) {
    warn(options, file,
         "dropped " + std::to_string(non_finite) + " triangles with non-finite vertices");
  }
  if (degenerate > 0) {
    warn(options, file, "dropped " + std::to_string(degenerate) + " degenerate triangles");
  }
  if (kept == 0) fail(file, "no valid triangles");
  warn_if_beyond_float_precision(scene, check_coordinate_range(scene, display_name(file)), file, options);

  std::size_t clamped = 0;
  for (Material& m : scene.materials) clamped += sanitize_material(m);
  if (!finite(scene.environment)) scene.environment = glm::vec3(0.0f);
  if (clamped > 0) {
    warn(options, file, "clamped the emission of " + std::to_string(clamped) +
                            " materials to 1e30 (more would overflow the image)");
  }
}

}  // namespace scene_detail

Aabb Scene::bounds() const {
  Aabb box;
  for (const glm::uvec3& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = t[k];
      if (v < positions.size()) box.grow(positions[v]);
    }
  }
  return box;
}

namespace {

Scene load_scene_file(const std::filesystem::path& path, const LoadOptions& options) {
  using namespace scene_detail;
  if (is_builtin_scene(path.string())) return make_builtin_scene(path.string());

  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    // Not a file: perhaps a scene of the project's manifest ("ponytail-7m").
    const std::filesystem::path manifest_path = default_manifest_path();
    if (!path.has_parent_path() && path.has_filename() && std::filesystem::is_regular_file(manifest_path, ec)) {
      const Manifest manifest = load_manifest(manifest_path);
      if (const ManifestEntry* entry = manifest.find(path.string())) return load_manifest_scene(*entry, options);
    }
    fail(path, "no such file");
  }
  if (!std::filesystem::is_regular_file(status)) fail(path, "not a regular file");

  const std::string ext = lowercase(path.extension().string());
  Scene scene;
  if (ext == ".gltf") {
    scene = load_gltf(path, /*binary=*/false, options);
  } else if (ext == ".glb") {
    scene = load_gltf(path, /*binary=*/true, options);
  } else if (ext == ".obj") {
    scene = load_obj(path, options);
  } else if (ext == ".tfx") {
    return make_strand_scene(load_tfx(path), HairOptions{}, path.string(), options);
  } else {
    fail(path, "unknown scene file extension '" + ext + "' (expected .gltf, .glb, .obj or .tfx)");
  }
  scene.source = path.string();
  sanitize(scene, path, options);
  // A file with no light of its own gets a white sky, so it renders as something.
  const bool emits = std::any_of(scene.materials.begin(), scene.materials.end(), [](const Material& m) {
    return m.emission.x > 0.0f || m.emission.y > 0.0f || m.emission.z > 0.0f;
  });
  if (!emits && scene.environment == glm::vec3(0.0f)) scene.environment = glm::vec3(1.0f);
  return scene;
}

}  // namespace

Scene load_scene(const std::filesystem::path& path, const LoadOptions& options) {
  return naming_out_of_memory(path.string(), "while loading the scene",
                              [&] { return load_scene_file(path, options); });
}

bool zero_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  const glm::vec3 n = glm::abs(glm::cross(b - a, c - a));
  return !scene_detail::finite(n) || std::max({n.x, n.y, n.z}) < std::numeric_limits<float>::min();
}

float largest_coordinate(const Scene& scene) {
  float largest = 0.0f;
  for (const glm::uvec3& t : scene.triangles)
    for (std::uint32_t v : {t.x, t.y, t.z}) {
      const glm::vec3 a = glm::abs(scene.positions[v]);
      largest = std::max({largest, a.x, a.y, a.z});
    }
  return largest;
}

float check_coordinate_range(const Scene& scene, const std::string& name) {
  const float largest = largest_coordinate(scene);
  auto number = [](float x) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", double(x));
    return std::string(text);
  };
  const std::string max = number(kMaxCoordinate);
  if (largest > kMaxCoordinate) {
    throw InputError(name + ": coordinates reach " + number(largest) + ", beyond the " + max +
                     " that float ray tracing handles here; scale the scene down");
  }
  if (largest < kMinSceneMagnitude) {
    throw InputError(name + ": coordinates reach only " + number(largest) + ", below the " +
                     number(kMinSceneMagnitude) + " that float ray tracing needs; scale the scene up");
  }
  if (scene.camera) {
    const glm::vec3 a = glm::abs(scene.camera->position);
    const float camera = std::max({a.x, a.y, a.z});
    if (!(camera <= kMaxCoordinate)) {
      throw InputError(name + ": the camera's position reaches " + number(camera) + ", beyond the " + max +
                       " that float ray tracing handles here");
    }
  }
  return largest;
}

Camera fit_camera(const Aabb& bounds, float aspect) {
  Camera camera;
  camera.yfov = 0.8f;
  const glm::vec3 extent = bounds.extent();
  if (bounds.empty() || !std::isfinite(extent.x) || !std::isfinite(extent.y) ||
      !std::isfinite(extent.z)) {
    return camera;
  }
  if (!(aspect > 0.0f) || !std::isfinite(aspect)) aspect = 1.0f;

  // Looking at the centre from the front, slightly above, just far enough that all
  // eight corners of the bounds project inside the frame (tighter than a bounding
  // sphere, so the object fills the view).
  const glm::vec3 center = bounds.center();
  const glm::vec3 direction = glm::normalize(glm::vec3(0.0f, 0.25f, 1.0f));  // centre -> eye
  const glm::vec3 right = glm::normalize(glm::cross(glm::vec3(0.0f, 1.0f, 0.0f), direction));
  const glm::vec3 up = glm::cross(direction, right);
  const float tan_v = std::tan(0.5f * camera.yfov), tan_h = tan_v * aspect;
  float distance = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::vec3 c((corner & 1) ? bounds.hi.x : bounds.lo.x, (corner & 2) ? bounds.hi.y : bounds.lo.y,
                      (corner & 4) ? bounds.hi.z : bounds.lo.z);
    const glm::vec3 r = c - center;
    const float depth = glm::dot(r, direction);  // towards the eye
    distance = std::max({distance, depth + std::abs(glm::dot(r, right)) / tan_h,
                         depth + std::abs(glm::dot(r, up)) / tan_v});
  }
  if (!(distance > 0.0f)) distance = 1.0f;  // a single point: any distance will do
  camera.position = center + direction * (distance * 1.05f);
  camera.target = center;
  camera.up = glm::vec3(0.0f, 1.0f, 0.0f);
  return camera;
}

}  // namespace subcull
