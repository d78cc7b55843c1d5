// manifest.h: the scene manifest (scenes/manifest.json): per scene its files, camera,
// lights, up axis, scale and hair options, for the benchmark harness and friends.
//
// Entry points: load_manifest() reads and checks a manifest (missing scene files are
// reported per entry, not fatal), load_manifest_scene() loads one entry.
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/hair.h"
#include "scene/scene.h"

namespace subcull {

// A light the manifest adds to its scene, as emissive geometry (both renderers light a
// scene by its emissive triangles).
// - quad: the parallelogram corner, corner + edge_u, corner + edge_u + edge_v,
//   corner + edge_v, emitting `radiance` (the integrator's emitters are two-sided).
// - sun: a distant light approximated by a quad: `direction_or_corner` points from the
//   scene towards the sun; the quad (a square of side 0.5 x the scene's bounding radius)
//   sits 3 bounding radii from the scene's centre in that direction, facing the centre.
//   Its radiance is `radiance`. edge_u and edge_v are unused.
struct ManifestLight {
  enum class Kind { sun, quad } kind = Kind::quad;
  glm::vec3 direction_or_corner{0.0f};
  glm::vec3 edge_u{0.0f};
  glm::vec3 edge_v{0.0f};
  glm::vec3 radiance{0.0f};
};

struct ManifestEntry {
  std::string name;                          // unique, e.g. "ponytail-7m"
  // Resolved paths (relative to the manifest or to the shared root); all files merged
  // into one scene; or one built-in name ("default", "hair-straight", "hair-curly").
  std::vector<std::filesystem::path> files;
  std::vector<std::string> tags;             // e.g. "hair", "quick", "large"
  std::optional<Camera> camera;              // else fit_camera()
  std::vector<ManifestLight> lights;
  std::string up = "y";                      // "y" or "z": z-up files are rotated to y-up
  float scale = 1.0f;
  HairOptions hair;                          // for .tfx files and procedural hair
  bool available = true;                     // every file exists
  std::string missing;                       // when not: "FILE: not found"
  // Added to the brief's fields:
  std::optional<glm::vec3> environment;      // sky radiance; else the loaders' choice
  std::string description;                   // one line for people

  bool has_tag(const std::string& tag) const;
};

struct Manifest {
  std::filesystem::path path;
  std::vector<ManifestEntry> scenes;
  std::filesystem::path shared_root;  // where "shared" files are resolved (added)

  // The entry of that name, or nullptr.
  const ManifestEntry* find(const std::string& name) const;
};

// InputError "FILE: problem" on a missing/malformed manifest; missing scene files are
// NOT errors (available = false, missing set).
Manifest load_manifest(const std::filesystem::path& path);
// The same, with the shared scenes resolved against `shared_root` instead of the
// manifest's own "shared_root" (tests and benchmarks pointing elsewhere).
Manifest load_manifest(const std::filesystem::path& path, const std::filesystem::path& shared_root);

// Loads and merges the entry's files, applies up/scale/hair options, camera, lights.
// InputError "FILE: problem" on bad input (a missing file included).
Scene load_manifest_scene(const ManifestEntry& entry, const LoadOptions& options = {});

// The project's manifest, scenes/manifest.json of the source tree this was built from.
std::filesystem::path default_manifest_path();

}  // namespace subcull
