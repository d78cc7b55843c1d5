// gpu_tracer.h: closest-hit and any-hit ray batches on the GPU (shaders/trace.comp),
// the device twin of the C++ reference traversal (trace/traversal.h): the same hits
// (Hit.prim = Scene triangle index, as closest_hit() returns) and the same counters,
// with culling off or by the ray-mask LUT against codebook masks.
//
// Uploads at creation: the child records (with each child's codebook index in meta
// bits 0..7 and its codebook table, the mask context, in bits 8..15 when culling), the
// leaf-ordered triangles, every codebook table and both LUT tables (layout in
// subcull_layout.h, SC_BINDING_*). Culling mode, R, the LUT face
// resolution, the stack size and any-hit are specialization constants, so the
// baseline kernel carries no culling code.
#pragma once
#include <cstdint>
#include <memory>
#include <span>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/device_bvh.h"
#include "gpu/vulkan_context.h"
#include "subcull_layout.h"
#include "trace/cpu_tracer.h"

namespace subcull::gpu {

// KernelVariant: gpu/device_bvh.h.

struct GpuTracerOptions {
  KernelVariant variant = KernelVariant::automatic;
  // Rays per dispatch; larger batches run as several dispatches.
  std::uint32_t chunk_rays = 1u << 20;
  // Copy rays and hits through staging buffers even where device memory is
  // mappable (the discrete-GPU path, for tests on integrated or CPU devices).
  bool force_staging = false;
  // Workgroups per grid row (0: the device limit); small values exercise the 2D grid.
  std::uint32_t max_groups_x = 0;
  // Sum counters in the subgroup before the atomics (where the device can); false:
  // one atomic per invocation, the path of devices without subgroup arithmetic.
  bool subgroup_reduce = true;
};

class GpuTracer {
 public:
  // `cull`: nullptr or RayMaskMode::none for no culling; else RayMaskMode::lut with
  // codebook or raw masks (InputError otherwise). The BVH and the cull data are
  // copied to the device; neither needs to outlive the tracer.
  GpuTracer(VulkanContext& ctx, const WideBvh& bvh, const CullData* cull = nullptr,
            const GpuTracerOptions& options = {});
  ~GpuTracer();
  GpuTracer(const GpuTracer&) = delete;
  GpuTracer& operator=(const GpuTracer&) = delete;

  // Traces every ray: closest hit, or with `any_hit` the first hit found (t, prim,
  // u, v of that triangle; prim == SC_NO_HIT when unoccluded). Adds this batch's
  // counters to `counters` (as closest_hits() does); `ray_kind` picks the device
  // counter slot (SC_RAY_KIND_*). `cost`, when not empty, receives box + triangle
  // tests per ray.
  void trace(std::span<const Ray> rays, std::span<Hit> hits, TraceCounters& counters, bool any_hit = false,
             std::uint32_t ray_kind = SC_RAY_KIND_PRIMARY, std::span<std::uint32_t> cost = {});

  // Device time of the last trace(): the dispatches between timestamps, seconds
  // (0 when the queue has no timestamps).
  double last_gpu_seconds() const { return last_gpu_seconds_; }
  // Compiles (and on drivers that compile late, runs once) both kernels, so a timed
  // trace() measures tracing only.
  void warm_up();

  std::uint32_t cull_mode() const { return bvh_.cull_mode(); }  // SC_CULL_*
  bool fast_variant() const { return fast_; }
  std::uint32_t stack_size() const { return bvh_.stack_size(); }
  std::uint64_t device_bytes() const { return bvh_.bytes(); }  // scene and mask data

 private:
  struct Io;
  const ComputePipeline& pipeline(bool any_hit);
  void trace_chunk(std::span<const Ray> rays, std::span<Hit> hits, std::span<std::uint32_t> cost,
                   bool any_hit, std::uint32_t ray_kind, TraceCounters& counters);

  VulkanContext& ctx_;
  GpuTracerOptions options_;
  bool fast_ = true;
  DeviceBvh bvh_;
  Buffer counters_, counters_readback_;
  std::unique_ptr<Io> io_;
  std::unique_ptr<ComputePipeline> pipelines_[2];
  TimestampPool timestamps_;
  double last_gpu_seconds_ = 0.0;
};

// tolerance_threshold(): gpu/device_bvh.h.

}  // namespace subcull::gpu
