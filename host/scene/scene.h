// scene.h: the one flat scene representation every loader produces.
//
// Entry points: load_scene() for a file or the built-in name "default", and
// make_default_scene() for the procedural scene a fresh clone renders.
#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "common/geometry.h"

namespace subcull {

struct Material {
  glm::vec3 base_color{0.8f};
  glm::vec3 emission{0.0f};
  float metallic = 0.0f;
  float roughness = 1.0f;
};

// A pinhole camera in world space.
struct Camera {
  glm::vec3 position{0.0f, 0.0f, 5.0f};
  glm::vec3 target{0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float yfov = 0.8f;  // vertical field of view, radians
};

struct Scene {
  std::string source;                       // file path or "default"
  std::vector<glm::vec3> positions;         // world-space vertex positions
  std::vector<glm::uvec3> triangles;        // indices into positions
  std::vector<std::uint32_t> material_ids;  // one per triangle, into materials
  // Index of each kept triangle in the file's load order (triangles dropped as
  // degenerate or non-finite leave gaps). `subcull trace` reports these indices.
  std::vector<std::uint32_t> source_index;
  // How many of the file's triangles were dropped as degenerate or non-finite, so
  // triangle_count() + dropped_triangles is the file's own triangle count.
  std::size_t dropped_triangles = 0;
  std::vector<Material> materials;
  std::optional<Camera> camera;             // the file's first camera, if any
  glm::vec3 environment{0.0f};              // uniform environment radiance

  std::size_t triangle_count() const { return triangles.size(); }
  Aabb bounds() const;
};

// Warnings go through this sink (one line each). Default: stderr.
using WarningSink = std::function<void(const std::string&)>;

struct LoadOptions {
  WarningSink warn;  // empty: print to stderr as "warning: ..."
};

// Loads .gltf, .glb, .obj or .tfx (TressFX strands as ribbons, see scene/hair.h) by
// extension, a built-in scene by name (is_builtin_scene()), or, when no such file
// exists, the scene of that name in the project's scenes/manifest.json (scene/manifest.h).
// Throws InputError with one line "FILE: problem" on anything fatal: a missing or
// malformed file, indices out of range, an unsupported required extension, a scene
// with no valid triangle. Degenerate or non-finite triangles and missing textures
// are dropped/ignored with one warning each kind, with a count.
Scene load_scene(const std::filesystem::path& path, const LoadOptions& options = {});

// "default", "hair-straight" or "hair-curly" (procedural, no file).
bool is_builtin_scene(const std::string& name);

struct ProceduralOptions {
  std::uint32_t strands = 3000;
  std::uint32_t segments_per_strand = 12;
  std::uint32_t seed = 1;
};

// The default scene: a ball of fur (long, thin, tilted strands as triangles) over a
// ground plane, lit by an emissive quad and a sky. Deterministic for a seed.
Scene make_default_scene(const ProceduralOptions& options = {});

// A camera that frames the scene's bounds from the front-above; used when the file
// has none.
Camera fit_camera(const Aabb& bounds, float aspect);

// The magnitudes float ray tracing handles here. The triangle test's products grow
// with the cube of the coordinates (relative to the ray's origin): past about 1e12 they
// overflow and every triangle is missed, below about 1e-13 they are subnormal (zero
// where a GPU flushes them). Within [2^-32, 2^32] neither happens, for the scene's
// largest |coordinate| and for a camera's position, and the renderers' results scale
// with the scene (scaling by a power of two scales every ray exactly; tests check it).
inline constexpr float kMinSceneMagnitude = 1.0f / 4294967296.0f;  // 2^-32
inline constexpr float kMaxCoordinate = 4294967296.0f;              // 2^32

// The largest radiance of an emitter or the environment: beyond it the image's float
// sums could overflow (4 samples of 1e38 are inf). Loading clamps materials to it with
// a warning (a manifest takes no number beyond 1e30).
inline constexpr float kMaxRadiance = 1e30f;

// The largest |coordinate| of the vertices of the scene's triangles.
float largest_coordinate(const Scene& scene);

// Whether a triangle has no area as the tracer sees it, in float: a cross product of
// its edges below the smallest normal float (which a GPU flushes to zero) or not
// finite. Loading drops such triangles.
bool zero_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c);

// Throws InputError "NAME: problem" when the scene's largest |vertex coordinate| (over
// its triangles) lies outside [kMinSceneMagnitude, kMaxCoordinate], or its camera's
// position beyond kMaxCoordinate; else returns the largest coordinate. Every loader's
// sanitize() and the manifest (after its scale) call it.
float check_coordinate_range(const Scene& scene, const std::string& name);

}  // namespace subcull
