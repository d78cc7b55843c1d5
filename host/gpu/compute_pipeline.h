// compute_pipeline.h: compute pipelines from embedded SPIR-V, with specialization
// constants, push constants (buffers go by device address) and at most one descriptor
// set (the traversal's texel buffers, texel_buffers.h),
// 2D dispatch grids beyond maxComputeWorkGroupCount[0], and timestamp queries.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "gpu/texel_buffers.h"
#include "gpu/vulkan_context.h"

namespace subcull::gpu {

// Specialization constants by constant_id; every value is 4 bytes (uint, float or
// VkBool32), as GLSL's scalar constants are.
class SpecConstants {
 public:
  SpecConstants& set(std::uint32_t id, std::uint32_t value);
  SpecConstants& set(std::uint32_t id, float value);
  SpecConstants& set(std::uint32_t id, bool value);
  // Valid while this object lives and is not changed.
  VkSpecializationInfo info() const;

 private:
  SpecConstants& set_raw(std::uint32_t id, std::uint32_t bits);
  std::vector<VkSpecializationMapEntry> entries_;
  std::vector<std::uint32_t> data_;
};

class ComputePipeline {
 public:
  // `set`: nullptr, or the descriptor set (set 0) every dispatch binds; it must
  // outlive the pipeline.
  ComputePipeline(VulkanContext& ctx, std::string name, std::span<const std::uint32_t> spirv,
                  const SpecConstants& constants, std::uint32_t push_constant_bytes,
                  const TexelBufferSet* set = nullptr);
  ~ComputePipeline();
  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;

  VkPipeline handle() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  const std::string& name() const { return name_; }

  // Binds the pipeline (and its set), pushes `push` (push_constant_bytes) and dispatches.
  void dispatch(VkCommandBuffer cmd, const void* push, std::uint32_t groups_x, std::uint32_t groups_y = 1,
                std::uint32_t groups_z = 1) const;
  // The same with the group counts read by the device from a VkDispatchIndirectCommand
  // at `offset` in `args` (a buffer with VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT).
  void dispatch_indirect(VkCommandBuffer cmd, const void* push, VkBuffer args, VkDeviceSize offset) const;

 private:
  VulkanContext& ctx_;
  std::string name_;
  std::uint32_t push_bytes_ = 0;
  const TexelBufferSet* set_ = nullptr;
  void bind(VkCommandBuffer cmd, const void* push) const;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

// Workgroups for `groups` groups when one dimension allows at most max_x: x * y >=
// groups, x <= max_x; the kernel computes its group as y * num_x + x and skips
// invocations past the end.
struct DispatchGrid {
  std::uint32_t x = 0, y = 0;
};
DispatchGrid dispatch_grid(std::uint64_t groups, std::uint32_t max_x);

// A global memory barrier: writes of `src` stages with `src_access` become visible to
// `dst` stages for `dst_access`.
void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags src_access,
                    VkPipelineStageFlags dst, VkAccessFlags dst_access);

// A pool of timestamp queries, reset in the command buffer that writes them.
class TimestampPool {
 public:
  TimestampPool(VulkanContext& ctx, std::uint32_t count);
  ~TimestampPool();
  TimestampPool(const TimestampPool&) = delete;
  TimestampPool& operator=(const TimestampPool&) = delete;

  bool supported() const { return pool_ != VK_NULL_HANDLE; }
  void reset(VkCommandBuffer cmd) const;
  void write(VkCommandBuffer cmd, std::uint32_t query, VkPipelineStageFlagBits stage) const;
  // Seconds between two written queries (after the submission finished); 0 when
  // timestamps are not supported.
  double seconds(std::uint32_t from, std::uint32_t to) const;
  // Seconds between consecutive queries 0..count-1 (count - 1 values, one read);
  // zeros when timestamps are not supported.
  std::vector<double> intervals(std::uint32_t count) const;
  std::uint32_t count() const { return count_; }

 private:
  VulkanContext& ctx_;
  std::uint32_t count_ = 0;
  VkQueryPool pool_ = VK_NULL_HANDLE;
};

}  // namespace subcull::gpu
