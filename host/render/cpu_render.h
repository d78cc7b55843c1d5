// cpu_render.h: a small CPU path tracer over the reference traversal.
//
// The GPU wavefront renderer replaces it as the main renderer; this one stays as the
// reference image for tests and as the renderer where no Vulkan device exists.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <optional>

#include "bvh/bvh.h"
#include "io/image_io.h"
#include "scene/scene.h"
#include "trace/cpu_tracer.h"

namespace subcull {

struct RenderSettings {
  std::uint32_t width = 640;
  std::uint32_t height = 360;
  std::uint32_t spp = 4;
  std::uint32_t max_depth = 4;  // path vertices after the camera
  std::uint32_t seed = 1;
  std::uint32_t threads = 0;    // 0: all hardware threads
  std::optional<Camera> camera; // overrides the scene's
};

struct RenderResult {
  Image image;                   // linear radiance, alpha = 1
  std::vector<float> cost;       // per pixel: box + triangle tests of all its rays / spp
  std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT> counters{};
  double seconds = 0.0;
};

// progress(done_rows, total_rows) is called from the calling thread.
using Progress = std::function<void(std::uint32_t, std::uint32_t)>;

RenderResult render_cpu(const Scene& scene, const WideBvh& bvh, const RenderSettings& settings,
                        const Progress& progress = {});

// A point just off the surface along the geometric normal n (facing the side the
// ray continues on), robust to the hit's magnitude (Waechter and Binder 2019).
glm::vec3 offset_ray_origin(const glm::vec3& p, const glm::vec3& n);

}  // namespace subcull
