// compute_pipeline.cpp: shader module, pipeline layout, pipeline, timestamps.
#include "gpu/compute_pipeline.h"

#include <algorithm>
#include <bit>

#include "common/error.h"

namespace subcull::gpu {

SpecConstants& SpecConstants::set_raw(std::uint32_t id, std::uint32_t bits) {
  for (const VkSpecializationMapEntry& e : entries_)
    if (e.constantID == id) {
      data_[e.offset / 4] = bits;
      return *this;
    }
  entries_.push_back({id, static_cast<std::uint32_t>(data_.size() * 4), 4});
  data_.push_back(bits);
  return *this;
}

SpecConstants& SpecConstants::set(std::uint32_t id, std::uint32_t value) { return set_raw(id, value); }
SpecConstants& SpecConstants::set(std::uint32_t id, float value) {
  return set_raw(id, std::bit_cast<std::uint32_t>(value));
}
SpecConstants& SpecConstants::set(std::uint32_t id, bool value) { return set_raw(id, value ? VK_TRUE : VK_FALSE); }

VkSpecializationInfo SpecConstants::info() const {
  VkSpecializationInfo info{};
  info.mapEntryCount = static_cast<std::uint32_t>(entries_.size());
  info.pMapEntries = entries_.data();
  info.dataSize = data_.size() * 4;
  info.pData = data_.data();
  return info;
}

ComputePipeline::ComputePipeline(VulkanContext& ctx, std::string name, std::span<const std::uint32_t> spirv,
                                 const SpecConstants& constants, std::uint32_t push_constant_bytes,
                                 const TexelBufferSet* set)
    : ctx_(ctx), name_(std::move(name)), push_bytes_(push_constant_bytes), set_(set) {
  VkDevice device = ctx.device();
  if (spirv.empty() || spirv[0] != 0x07230203u) throw RuntimeError("pipeline '" + name_ + "': not SPIR-V");

  VkShaderModuleCreateInfo mci{};

  mci.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
  mci.codeSize = spirv.size_bytes();
  mci.pCode = spirv.data();
  VkShaderModule module = VK_NULL_HANDLE;
  check(vkCreateShaderModule(device, &mci, nullptr, &module), ("vkCreateShaderModule '" + name_ + "'").c_str());

  try {
    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
    VkPipelineLayoutCreateInfo lci{};
    lci.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    lci.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
    lci.pPushConstantRanges = &range;
    const VkDescriptorSetLayout set_layout = set ? set->layout() : VK_NULL_HANDLE;
    lci.setLayoutCount = set ? 1 : 0;
    lci.pSetLayouts = &set_layout;
    check(vkCreatePipelineLayout(device, &lci, nullptr, &layout_), "vkCreatePipelineLayout");

    const VkSpecializationInfo spec = constants.info();
    VkComputePipelineCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    pci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    pci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pci.stage.module = module;
    pci.stage.pName = "main";
    pci.stage.pSpecializationInfo = &spec;
    pci.layout = layout_;
    check(vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &pci, nullptr, &pipeline_),
          ("vkCreateComputePipelines '" + name_ + "'").c_str());
  } catch (...) {
    vkDestroyShaderModule(device, module, nullptr);
    if (layout_) vkDestroyPipelineLayout(device, layout_, nullptr);
    throw;
  }
  vkDestroyShaderModule(device, module, nullptr);
}

ComputePipeline::~ComputePipeline() {
  if (ctx_.has_pending()) ctx_.wait_idle();
  if (pipeline_) vkDestroyPipeline(ctx_.device(), pipeline_, nullptr);
  if (layout_) vkDestroyPipelineLayout(ctx_.device(), layout_, nullptr);
}

void ComputePipeline::bind(VkCommandBuffer cmd, const void* push) const {
  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_);
  if (set_) {
    const VkDescriptorSet set = set_->set();
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout_, 0, 1, &set, 0, nullptr);
  }
  if (push_bytes_) vkCmdPushConstants(cmd, layout_, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes_, push);
}

void ComputePipeline::dispatch(VkCommandBuffer cmd, const void* push, std::uint32_t groups_x,
                               std::uint32_t groups_y, std::uint32_t groups_z) const {
  bind(cmd, push);
  vkCmdDispatch(cmd, groups_x, groups_y, groups_z);
}

void ComputePipeline::dispatch_indirect(VkCommandBuffer cmd, const void* push, VkBuffer args,
                                        VkDeviceSize offset) const {
  bind(cmd, push);
  vkCmdDispatchIndirect(cmd, args, offset);
}

void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags src_access,
                    VkPipelineStageFlags dst, VkAccessFlags dst_access) {
  VkMemoryBarrier b{};
  b.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  b.srcAccessMask = src_access;
  b.dstAccessMask = dst_access;
  vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
}

DispatchGrid dispatch_grid(std::uint64_t groups, std::uint32_t max_x) {
  if (groups == 0) return {0, 0};
  max_x = std::max(max_x, 1u);
  const std::uint64_t x = std::min<std::uint64_t>(groups, max_x);
  const std::uint64_t y = (groups + x - 1) / x;
  if (y > 65535u) throw RuntimeError("dispatch of " + std::to_string(groups) + " workgroups is too large");
  return {static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y)};
}

TimestampPool::TimestampPool(VulkanContext& ctx, std::uint32_t count) : ctx_(ctx), count_(count) {
  if (ctx.features().timestamp_valid_bits == 0 || count == 0) return;
  VkQueryPoolCreateInfo qci{};
  qci.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
  qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
  qci.queryCount = count;
  check(vkCreateQueryPool(ctx.device(), &qci, nullptr, &pool_), "vkCreateQueryPool");
}

TimestampPool::~TimestampPool() {
  if (!pool_) return;
  if (ctx_.has_pending()) ctx_.wait_idle();
  vkDestroyQueryPool(ctx_.device(), pool_, nullptr);
}

void TimestampPool::reset(VkCommandBuffer cmd) const {
  if (pool_) vkCmdResetQueryPool(cmd, pool_, 0, count_);
}

void TimestampPool::write(VkCommandBuffer cmd, std::uint32_t query, VkPipelineStageFlagBits stage) const {
  if (pool_) vkCmdWriteTimestamp(cmd, stage, pool_, query);
}

double TimestampPool::seconds(std::uint32_t from, std::uint32_t to) const {
  if (!pool_) return 0.0;
  std::uint64_t t[2] = {0, 0};
  for (int k = 0; k < 2; ++k)
    check(vkGetQueryPoolResults(ctx_.device(), pool_, k ? to : from, 1, sizeof(std::uint64_t), &t[k],
                                sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
          "vkGetQueryPoolResults");
  const std::uint32_t bits = ctx_.features().timestamp_valid_bits;
  const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1ull);
  const std::uint64_t ticks = (t[1] - t[0]) & mask;
  return static_cast<double>(ticks) * ctx_.features().timestamp_period_ns * 1e-9;
}

}  // namespace subcull::gpu

namespace subcull::gpu {

std::vector<double> TimestampPool::intervals(std::uint32_t count) const {
  std::vector<double> out(count > 1 ? count - 1 : 0, 0.0);
  if (!pool_ || count < 2) return out;
  if (count > count_) throw RuntimeError("TimestampPool::intervals: more queries than the pool holds");
  std::vector<std::uint64_t> t(count);
  check(vkGetQueryPoolResults(ctx_.device(), pool_, 0, count, t.size() * sizeof(std::uint64_t), t.data(),
                              sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
        "vkGetQueryPoolResults");
  const std::uint32_t bits = ctx_.features().timestamp_valid_bits;
  const std::uint64_t mask = bits >= 64 ? ~0ull : ((1ull << bits) - 1ull);
  for (std::uint32_t i = 0; i + 1 < count; ++i)
    out[i] = static_cast<double>((t[i + 1] - t[i]) & mask) * ctx_.features().timestamp_period_ns * 1e-9;
  return out;
}

}  // namespace subcull::gpu
