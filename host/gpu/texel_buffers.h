// texel_buffers.h: buffers the kernels read through uniform texel buffer views, bound
// as one descriptor set.
//
// Why not buffer device addresses, as for every other buffer: on a SIMD-on-CPU driver
// (lavapipe) a load through an address is a scalar load per lane and per 32- or 64-bit
// component, while a texel fetch gathers a whole 128-bit texel per lane; random 32-byte
// records read about 4x faster as two RGBA32UI texels than as four 64-bit words
// (docs/experiments.md, "Session 4: texel fetches"). The traversal's read-only data (children,
// triangles, codebook, LUT) goes this way.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "gpu/buffer.h"
#include "gpu/vulkan_context.h"

namespace subcull::gpu {

struct TexelView {
  std::uint32_t binding = 0;
  const Buffer* buffer = nullptr;  // made with VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT
  VkFormat format = VK_FORMAT_R32G32B32A32_UINT;  // a 32-bit-channel UINT format
};

// A descriptor set of uniform texel buffer views, one per binding, over whole buffers,
// for the compute stage. The buffers must outlive it.
class TexelBufferSet {
 public:
  TexelBufferSet() = default;
  TexelBufferSet(VulkanContext& ctx, std::span<const TexelView> views);
  ~TexelBufferSet();
  TexelBufferSet(TexelBufferSet&& o) noexcept;
  TexelBufferSet& operator=(TexelBufferSet&& o) noexcept;
  TexelBufferSet(const TexelBufferSet&) = delete;
  TexelBufferSet& operator=(const TexelBufferSet&) = delete;

  // Throws InputError "scene too large for the device: ..." naming the buffer when a
  // view of `bytes` bytes in texels of `format` exceeds maxTexelBufferElements.
  static void check_texels(const VulkanContext& ctx, const std::string& name, VkDeviceSize bytes,
                           VkFormat format);

  VkDescriptorSetLayout layout() const { return layout_; }
  VkDescriptorSet set() const { return set_; }

 private:
  void release();

  VulkanContext* ctx_ = nullptr;
  VkDescriptorSetLayout layout_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkDescriptorSet set_ = VK_NULL_HANDLE;
  std::vector<VkBufferView> views_;
};

}  // namespace subcull::gpu
