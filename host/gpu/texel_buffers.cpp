// texel_buffers.cpp: buffer views, their descriptor set layout, pool and set.
#include "gpu/texel_buffers.h"

#include <algorithm>
#include <utility>

#include "common/error.h"

namespace subcull::gpu {

namespace {

std::uint32_t texel_bytes(VkFormat format) {
  switch (format) {
    case VK_FORMAT_R32_UINT: return 4;
    case VK_FORMAT_R32G32_UINT: return 8;
    case VK_FORMAT_R32G32B32A32_UINT: return 16;
    default: throw RuntimeError("texel buffer view: unsupported format " + std::to_string(format));
  }
}

}  // namespace

void TexelBufferSet::check_texels(const VulkanContext& ctx, const std::string& name, VkDeviceSize bytes,
                                  VkFormat format) {
  const std::uint32_t size = texel_bytes(format);
  const VkDeviceSize texels = bytes / size;
  const VkDeviceSize limit = ctx.features().max_texel_buffer_elements;
  if (texels <= limit) return;
  throw InputError("scene too large for the device: buffer '" + name + "' needs " + std::to_string(texels) +
                   " texels of " + std::to_string(size) + " bytes > " + std::to_string(limit) +
                   " (maxTexelBufferElements of " + ctx.device_info().name + ")");
}

TexelBufferSet::TexelBufferSet(VulkanContext& ctx, std::span<const TexelView> views) : ctx_(&ctx) {
  VkDevice device = ctx.device();
  try {
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    for (const TexelView& v : views) {
      check_texels(ctx, v.buffer->name(), v.buffer->size(), v.format);
      bindings.push_back({v.binding, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
      VkBufferViewCreateInfo vci{};
      vci.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
      vci.buffer = v.buffer->handle();
      vci.format = v.format;
      vci.offset = 0;
      vci.range = VK_WHOLE_SIZE;
      VkBufferView view = VK_NULL_HANDLE;
      check(vkCreateBufferView(device, &vci, nullptr, &view), ("vkCreateBufferView '" + v.buffer->name() + "'").c_str());
      views_.push_back(view);
    }

    VkDescriptorSetLayoutCreateInfo lci{};
    lci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    lci.bindingCount = static_cast<std::uint32_t>(bindings.size());
    lci.pBindings = bindings.data();
    check(vkCreateDescriptorSetLayout(device, &lci, nullptr, &layout_), "vkCreateDescriptorSetLayout");

    const VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                    static_cast<std::uint32_t>(std::max<std::size_t>(views.size(), 1))};
    VkDescriptorPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pci.maxSets = 1;
    pci.poolSizeCount = 1;
    pci.pPoolSizes = &size;
    check(vkCreateDescriptorPool(device, &pci, nullptr, &pool_), "vkCreateDescriptorPool");

    VkDescriptorSetAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
    ai.descriptorPool = pool_;
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout_;
    check(vkAllocateDescriptorSets(device, &ai, &set_), "vkAllocateDescriptorSets");

    std::vector<VkWriteDescriptorSet> writes(views.size());
    for (std::size_t i = 0; i < views.size(); ++i) {
      VkWriteDescriptorSet& w = writes[i];
      w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
      w.dstSet = set_;
      w.dstBinding = views[i].binding;
      w.descriptorCount = 1;
      w.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      w.pTexelBufferView = &views_[i];
    }
    vkUpdateDescriptorSets(device, static_cast<std::uint32_t>(writes.size()), writes.data(), 0, nullptr);
  } catch (...) {
    release();
    throw;
  }
}

TexelBufferSet::~TexelBufferSet() { release(); }

TexelBufferSet::TexelBufferSet(TexelBufferSet&& o) noexcept { *this = std::move(o); }

TexelBufferSet& TexelBufferSet::operator=(TexelBufferSet&& o) noexcept {
  if (this != &o) {
    release();
    ctx_ = std::exchange(o.ctx_, nullptr);
    layout_ = std::exchange(o.layout_, VK_NULL_HANDLE);
    pool_ = std::exchange(o.pool_, VK_NULL_HANDLE);
    set_ = std::exchange(o.set_, VK_NULL_HANDLE);
    views_ = std::move(o.views_);
    o.views_.clear();
  }
  return *this;
}

void TexelBufferSet::release() {
  if (!ctx_) return;
  if (ctx_->has_pending()) ctx_->wait_idle();
  VkDevice device = ctx_->device();
  if (pool_) vkDestroyDescriptorPool(device, pool_, nullptr);  // frees the set
  if (layout_) vkDestroyDescriptorSetLayout(device, layout_, nullptr);
  for (VkBufferView v : views_) vkDestroyBufferView(device, v, nullptr);
  views_.clear();
  pool_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  set_ = VK_NULL_HANDLE;
  ctx_ = nullptr;
}

}  // namespace subcull::gpu
