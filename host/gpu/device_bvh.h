// device_bvh.h: a wide BVH (and its culling data) in device buffers, as the traversal
// of shaders/traverse.glsl reads it, and the specialization constants that go with it.
// GpuTracer (ray batches) and the wavefront renderer (render/gpu_render.h) both trace
// through one.
//
// Uploads: the child records (with each child's codebook index in meta bits 0..7 and
// its codebook table, the mask context, in bits 8..15 when culling), the leaf-ordered
// triangles, every codebook table and both LUT tables (layout in subcull_layout.h,
// SC_BINDING_*), and binds them as the traversal's texel buffer set.
#pragma once
#include <cstdint>

#include "bvh/bvh.h"
#include "cull/culling.h"
#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/texel_buffers.h"
#include "gpu/vulkan_context.h"
#include "subcull_layout.h"

namespace subcull::gpu {

enum class KernelVariant {
  automatic,  // fast when the device has its features, else portable
  fast,       // doubles, 64-bit atomics, fp32 NaN preservation (spirv::trace_fast)
  portable,   // none of them (spirv::trace_portable)
};

// Whether the fast kernels run for `variant` on this device; InputError when `fast`
// is asked for and the device lacks a feature.
bool use_fast_kernels(const VulkanContext& ctx, KernelVariant variant);

class DeviceBvh {
 public:
  // `cull`: nullptr or RayMaskMode::none for no culling; else RayMaskMode::lut with
  // codebook or raw masks, and optionally triangle masks stored alike (InputError
  // otherwise). Nothing needs to outlive the constructor.
  DeviceBvh(VulkanContext& ctx, const WideBvh& bvh, const CullData* cull);

  // The traversal's specialization constants (SC_SPEC_*).
  SpecConstants constants(bool any_hit, bool subgroup_reduce) const;

  std::uint32_t cull_mode() const { return cull_mode_; }  // SC_CULL_*
  std::uint32_t res() const { return res_; }
  std::uint32_t stack_size() const { return stack_size_; }
  std::uint32_t root() const { return root_; }
  glm::vec3 center() const { return center_; }
  std::uint64_t bytes() const;  // scene and mask data
  // The codebook tables (or raw masks) and the ray-mask LUT as uploaded; 0 without
  // culling. CullData::mask_bytes() and lut_bytes() count the same (the children's
  // codes apart); with triangle masks the codebook holds their tables too
  // (CullData::triangle_mask_bytes(), the triangles' codes apart).
  std::uint64_t mask_bytes() const { return codebook_.size(); }
  std::uint64_t lut_bytes() const { return lut_.size(); }
  // The leaf-ordered triangles (Triangle[], WideBvh::triangles), for shading by address.
  VkDeviceAddress triangles_address() const { return triangles_.address(); }

  // Set 0 of every kernel that traverses (SC_BINDING_* of subcull_layout.h).
  const TexelBufferSet& traversal_set() const { return set_; }

  // RuntimeError when the error words of a counter buffer (SC_COUNTER_ERROR_WORD,
  // SC_COUNTER_LOOP_LIMIT_WORD) say that a traversal of this BVH stopped early.
  void check_traversal_errors(const std::uint64_t (&words)[SC_COUNTER_WORDS]) const;

 private:
  std::uint32_t cull_mode_ = SC_CULL_NONE;
  std::uint32_t res_ = 4, face_res_ = 4, stack_size_ = 64;
  float tolerance_ = 0.0f;
  std::uint32_t root_ = 0;
  glm::vec3 center_{0.0f};
  Buffer children_, triangles_, codebook_, lut_;
  TexelBufferSet set_;  // views of the four buffers above (destroyed before them)
  std::uint32_t width_ = 4;  // children per node at most (SC_SPEC_WIDTH)
  bool triangle_masks_ = false;  // SC_SPEC_TRIANGLE_MASKS
};

// The tolerance as a float f with (double(e) < tolerance) == (e < f) for every float e.
float tolerance_threshold(double tolerance);

// (low, high) words of a device address, as the kernels' uvec2.
inline uvec2 address_words(VkDeviceAddress a) {
  return {static_cast<std::uint32_t>(a & 0xFFFFFFFFull), static_cast<std::uint32_t>(a >> 32)};
}

}  // namespace subcull::gpu
