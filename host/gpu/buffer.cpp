// buffer.cpp: buffer creation, size checks, mapped and staged transfers.
#include "gpu/buffer.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "common/error.h"
#include "common/host_memory.h"

namespace subcull::gpu {

namespace {

constexpr VkDeviceSize kMinBytes = 16;
constexpr VkDeviceSize kStagingChunk = VkDeviceSize(64) << 20;

}  // namespace

VkDeviceSize Buffer::max_bytes(const VulkanContext& ctx) {
  const DeviceFeatures& f = ctx.features();
  if (!f.max_buffer_bytes || !f.max_allocation_bytes) return std::max(f.max_buffer_bytes, f.max_allocation_bytes);
  return std::min(f.max_buffer_bytes, f.max_allocation_bytes);
}

void Buffer::check_size(const VulkanContext& ctx, const std::string& name, VkDeviceSize bytes) {
  const VkDeviceSize limit = max_bytes(ctx);
  if (!limit || bytes <= limit) return;
  const bool allocation = limit == ctx.features().max_allocation_bytes;
  throw InputError("scene too large for the device: buffer '" + name + "' needs " + mib_string(bytes) + " MiB > " +
                   mib_string(limit) + " MiB (" + (allocation ? "maxMemoryAllocationSize" : "maxBufferSize") + " of " +
                   ctx.device_info().name + ")");
}

Buffer::Buffer(VulkanContext& ctx, std::string name, VkDeviceSize bytes, Memory memory, bool map_device,
               VkBufferUsageFlags extra_usage)
    : ctx_(&ctx), name_(std::move(name)), size_(bytes) {
  check_size(ctx, name_, bytes);
  VkDevice device = ctx.device();
  VkBufferCreateInfo bci{};
  bci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  bci.size = std::max(bytes, kMinBytes);
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
              VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT | extra_usage;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  check(vkCreateBuffer(device, &bci, nullptr, &buffer_), ("vkCreateBuffer '" + name_ + "'").c_str());

  try {
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, buffer_, &req);
    constexpr VkMemoryPropertyFlags kHost = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    std::uint32_t type = UINT32_MAX;
    bool map = false;
    switch (memory) {
      case Memory::device:
        if (map_device && ctx.features().device_local_mappable) {
          type = ctx.find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | kHost);
          map = type != UINT32_MAX;
        }
        if (type == UINT32_MAX) type = ctx.find_memory_type(req.memoryTypeBits, 0, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        break;
      case Memory::host:
        type = ctx.find_memory_type(req.memoryTypeBits, kHost);
        map = true;
        break;
      case Memory::readback:
        type = ctx.find_memory_type(req.memoryTypeBits, kHost, VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
        map = true;
        break;
    }
    if (type == UINT32_MAX) throw RuntimeError("no suitable Vulkan memory type for buffer '" + name_ + "'");

    VkMemoryAllocateFlagsInfo flags{};

    flags.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO;
    flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
    VkMemoryAllocateInfo mai{};
    mai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    mai.pNext = &flags;
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = type;
    // A CPU driver's device memory is host memory, which Linux overcommits: check it
    // here, or a buffer too large would be met by the OOM killer, not by an error.
    if (ctx.device_info().type == VK_PHYSICAL_DEVICE_TYPE_CPU)
      check_host_memory("", "buffer '" + name_ + "' of " + ctx.device_info().name, req.size);
    const VkResult r = vkAllocateMemory(device, &mai, nullptr, &memory_);
    if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
      throw InputError("scene too large for the device: buffer '" + name_ + "' (" + mib_string(bytes) +
                       " MiB) does not fit in the memory of " + ctx.device_info().name + " (" + result_name(r) + ")");
    check(r, ("vkAllocateMemory '" + name_ + "'").c_str());
    check(vkBindBufferMemory(device, buffer_, memory_, 0), "vkBindBufferMemory");
    if (map) check(vkMapMemory(device, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");

    VkBufferDeviceAddressInfo ai{};

    ai.sType = VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO;
    ai.buffer = buffer_;
    address_ = vkGetBufferDeviceAddress(device, &ai);
  } catch (...) {
    release();
    throw;
  }
}

Buffer::~Buffer() { release(); }

Buffer::Buffer(Buffer&& o) noexcept { *this = std::move(o); }

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    release();
    ctx_ = std::exchange(o.ctx_, nullptr);
    name_ = std::move(o.name_);
    buffer_ = std::exchange(o.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
    size_ = std::exchange(o.size_, 0);
    address_ = std::exchange(o.address_, 0);
    mapped_ = std::exchange(o.mapped_, nullptr);
  }
  return *this;
}

void Buffer::release() {
  if (!ctx_) return;
  VkDevice device = ctx_->device();
  // Work that timed out may still use the buffer: let it finish first.
  if ((buffer_ || memory_) && ctx_->has_pending()) ctx_->wait_idle();
  if (buffer_) vkDestroyBuffer(device, buffer_, nullptr);
  if (memory_) vkFreeMemory(device, memory_, nullptr);  // unmaps
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  address_ = 0;
}

void Buffer::upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset) {
  if (bytes == 0) return;
  if (offset + bytes > size_) throw RuntimeError("upload beyond the end of buffer '" + name_ + "'");
  if (mapped_) {
    ctx_->finish_pending();  // work that timed out may still use this buffer
    std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
    return;
  }
  const VkDeviceSize chunk = std::min(bytes, kStagingChunk);
  Buffer staging(*ctx_, name_ + " (staging)", chunk, Memory::host);
  for (VkDeviceSize done = 0; done < bytes; done += chunk) {
    const VkDeviceSize n = std::min(chunk, bytes - done);
    std::memcpy(staging.mapped(), static_cast<const char*>(data) + done, n);
    ctx_->submit_and_wait("buffer upload", [&](VkCommandBuffer cmd) {
      const VkBufferCopy region{0, offset + done, n};
      vkCmdCopyBuffer(cmd, staging.handle(), buffer_, 1, &region);
      VkMemoryBarrier barrier{};
      barrier.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
      barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                           &barrier, 0, nullptr, 0, nullptr);
    });
  }
}

void Buffer::download(void* data, VkDeviceSize bytes, VkDeviceSize offset) const {
  if (bytes == 0) return;
  if (offset + bytes > size_) throw RuntimeError("download beyond the end of buffer '" + name_ + "'");
  if (mapped_) {
    ctx_->finish_pending();
    std::memcpy(data, static_cast<const char*>(mapped_) + offset, bytes);
    return;
  }
  const VkDeviceSize chunk = std::min(bytes, kStagingChunk);
  Buffer staging(*ctx_, name_ + " (readback)", chunk, Memory::readback);
  for (VkDeviceSize done = 0; done < bytes; done += chunk) {
    const VkDeviceSize n = std::min(chunk, bytes - done);
    ctx_->submit_and_wait("buffer download", [&](VkCommandBuffer cmd) {
      VkMemoryBarrier before{};
      before.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
      before.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
      before.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &before,
                           0, nullptr, 0, nullptr);
      const VkBufferCopy region{offset + done, 0, n};
      vkCmdCopyBuffer(cmd, buffer_, staging.handle(), 1, &region);
      VkMemoryBarrier after{};
      after.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
      after.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      after.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &after, 0,
                           nullptr, 0, nullptr);
    });
    std::memcpy(static_cast<char*>(data) + done, staging.mapped(), n);
  }
}

}  // namespace subcull::gpu
