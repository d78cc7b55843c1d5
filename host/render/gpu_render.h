// gpu_render.h: the wavefront path tracer on the Vulkan device (Laine, Karras, Aila
// 2013; pbrt-v4's wavefront integrator), the main renderer. Entry point: render_gpu(),
// or a GpuRenderer to render one scene several times.
//
// Path state lives in storage buffers as structure of arrays, one slot per path in
// flight (min(pixels, max_paths), so memory stays fixed at any resolution). A batch is
// one sample of a run of pixels, one command buffer of stages, each one dispatch:
//   generate                 camera rays for every slot, into the bounce-0 ray queue
//   for bounce 0..max_depth:
//     extend                 closest hit (traverse.glsl, as trace.comp) -> miss or hit queue
//     miss                   environment radiance
//     shade                  emission (MIS), NEE shadow ray -> shadow queue, BSDF sample,
//                            Russian roulette -> the next bounce's ray queue
//     connect                any hit of the shadow rays; clear ones add their weight
//   accumulate               each slot's radiance and cost into its pixel
// Queues are filled with atomic counters, and each consuming stage is a
// vkCmdDispatchIndirect sized by its queue (the pushing invocations keep the dispatch
// size next to the count). Culling mode and R are specialization constants of the
// extend and connect kernels. Counters per ray kind come from the traversal (subgroup
// reduced, 64-bit), a per-pixel cost buffer feeds the heatmap, and every stage is
// timed with timestamp queries.
//
// Determinism: random numbers depend only on (seed, pixel, sample, bounce, dimension);
// each path writes only its own slot; a batch holds a pixel at most once and batches
// run in sample order, so each pixel adds its samples in sample order. The image is
// therefore the same for any batch size and scheduling, and bit-identical with culling
// on and off (culling never changes a hit).
#pragma once
#include <cstdint>
#include <memory>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "gpu/device_bvh.h"
#include "gpu/vulkan_context.h"
#include "render/render_types.h"
#include "scene/scene.h"

namespace subcull {

struct GpuRenderOptions {
  gpu::KernelVariant variant = gpu::KernelVariant::automatic;
  // Sum counters in the subgroup before the atomics (where the device can).
  bool subgroup_reduce = true;
  // Keep every buffer unmapped and copy through staging buffers even where device
  // memory is mappable (the discrete-GPU path, for tests on CPU devices).
  bool force_staging = false;
};

class GpuRenderer {
 public:
  // Uploads the BVH, the culling data (nullptr or RayMaskMode::none: no culling; else
  // the LUT with codebook masks, as GpuTracer), the triangles, materials and light
  // table, and creates the pipelines. Nothing needs to outlive the constructor.
  GpuRenderer(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh, const CullData* cull = nullptr,
              const GpuRenderOptions& options = {});
  ~GpuRenderer();
  GpuRenderer(const GpuRenderer&) = delete;
  GpuRenderer& operator=(const GpuRenderer&) = delete;

  // settings.threads is ignored; max_paths bounds the paths in flight (clamped to
  // [1, 2^22]). InputError for an empty image, no samples or max_depth above 64.
  // Buffers and pipelines are made (and shaders compiled) by the first call only, so a
  // viewer can call it once per frame with spp 1 and first_sample counting up: the
  // image is then each sample on its own, and adding them in order on the host gives
  // the sums of one render of all of them bit for bit.
  RenderResult render(const RenderSettings& settings, const Progress& progress = {});

  std::uint32_t cull_mode() const;    // SC_CULL_*
  bool fast_variant() const;
  std::uint64_t scene_bytes() const;  // BVH, masks, triangles, materials, lights

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One render with a fresh GpuRenderer: the GPU twin of render_cpu().
RenderResult render_gpu(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh,
                        const RenderSettings& settings, const Progress& progress = {},
                        const CullData* cull = nullptr, const GpuRenderOptions& options = {});

}  // namespace subcull
