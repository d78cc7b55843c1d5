// render_types.h: what both renderers (render_cpu(), render_gpu()) take and return.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "io/image_io.h"
#include "scene/scene.h"
#include "subcull_layout.h"
#include "trace/cpu_tracer.h"
#include "wavefront_layout.h"

namespace subcull {

// The most samples one pixel accumulates (render --spp, the viewer's frames). Pixels sum
// their samples in float: at 2^16 samples an added sample still keeps all but its last
// 8 bits, while past about 2^24 a sample below the mean rounds away entirely and the
// image darkens.
inline constexpr std::uint32_t kMaxSamplesPerPixel = 1u << 16;

struct RenderSettings {
  std::uint32_t width = 640;
  std::uint32_t height = 360;
  std::uint32_t spp = 4;
  // Traces samples [first_sample, first_sample + spp) with the random numbers a full
  // render gives them, so frames of one sample each add up to a render of many (the
  // viewer's progressive accumulation).
  std::uint32_t first_sample = 0;
  std::uint32_t max_depth = 4;   // bounces after the camera ray (paths of at most max_depth + 1 rays)
  std::uint32_t seed = 1;
  std::uint32_t threads = 0;     // CPU: 0 = all hardware threads
  std::optional<Camera> camera;  // overrides the scene's
  // GPU: paths in flight (the path state is sized for min(pixels, max_paths)); the
  // image does not depend on it.
  std::uint32_t max_paths = 1u << 20;
};

// Device time of one wavefront stage, summed over the render.
struct StageTime {
  std::string name;
  double seconds = 0.0;
  std::uint64_t dispatches = 0;
};

struct RenderResult {
  Image image;                   // linear radiance, alpha = 1
  std::vector<float> cost;       // per pixel: box + triangle tests of all its rays / spp
  std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT> counters{};  // per SC_RAY_KIND_*
  double seconds = 0.0;          // wall time of the render (GPU: without setup_seconds)
  std::string device;            // "cpu" or the Vulkan device's name
  // GPU only.
  std::vector<StageTime> stages;   // generate, extend (primary), extend (secondary), miss, shade, connect, accumulate
  std::array<double, gpu::SC_RAY_KIND_COUNT> trace_seconds{};  // device time of the stage that traced each kind
  double setup_seconds = 0.0;      // buffers, pipelines and the warm-up dispatch (shader compiles)
  std::uint64_t device_bytes = 0;  // GPU memory: scene, masks, path state, queues, image
  std::uint32_t paths_in_flight = 0;
  std::uint32_t batches = 0;
  // Per bounce, summed over batches, indexed by gpu::SC_WF_QUEUE_*: rays traced,
  // misses, hits, shadow rays.
  std::vector<std::array<std::uint64_t, 4>> queue_lengths;

  double rays_per_second(std::uint32_t kind) const {
    return trace_seconds[kind] > 0.0 ? double(counters[kind].rays) / trace_seconds[kind] : 0.0;
  }
};

struct RenderProgress {
  double fraction = 0.0;            // of the whole render
  std::uint32_t samples_done = 0;   // complete samples per pixel
  std::uint32_t samples_total = 0;
  double seconds = 0.0;             // since the render started
  std::uint64_t rays = 0;           // traced so far (all kinds)
};

// Called from the calling thread, at least once at the end.
using Progress = std::function<void(const RenderProgress&)>;

}  // namespace subcull
