// scene_internal.h: what the loaders of host/scene share (private to host/scene).
#pragma once
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "common/error.h"
#include "scene/scene.h"

namespace subcull::scene_detail {

// The file's name as messages show it.
inline std::string display_name(const std::filesystem::path& path) { return path.string(); }

// Throws InputError "FILE: problem" as one line: any line breaks in `problem` (third-party
// error texts have them) are collapsed into "; ".
[[noreturn]] void fail(const std::filesystem::path& file, const std::string& problem);

// Sends "FILE: message" to the options' sink, or to stderr as "warning: ...".
void warn(const LoadOptions& options, const std::filesystem::path& file,
          const std::string& message);

// Hands out the index of a default material, appending it to scene.materials the first
// time a triangle needs it.
class DefaultMaterial {
 public:
  std::uint32_t id(Scene& scene);

 private:
  std::optional<std::uint32_t> id_;
};

// The loaders fill positions, triangles (in the file's load order), material_ids,
// materials and camera; sanitize() then drops non-finite and zero-area triangles (one
// warning per kind, with the count), fills source_index and dropped_triangles, and fails
// when no triangle is left.
void sanitize(Scene& scene, const std::filesystem::path& file, const LoadOptions& options);

Scene load_gltf(const std::filesystem::path& path, bool binary, const LoadOptions& options);
Scene load_obj(const std::filesystem::path& path, const LoadOptions& options);

}  // namespace subcull::scene_detail
