// buffer.h: storage buffers addressed by the kernels through their device address.
//
// Every buffer is a storage buffer with a device address (so no descriptor and no
// maxStorageBufferRange limit applies), usable as a transfer source and destination,
// and has its own allocation. Sizes are checked against the device's buffer and
// allocation limits first: a buffer that cannot exist is an InputError
// "scene too large for the device: ..." that names it. The traversal's read-only
// buffers are also made with VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT and read through
// texel views (texel_buffers.h), which lavapipe reads several times faster.
#pragma once
#include <cstdint>
#include <span>
#include <string>

#include <vulkan/vulkan.h>

#include "gpu/vulkan_context.h"

namespace subcull::gpu {

enum class Memory {
  device,    // device local; mapped too when the device's local memory is host visible
  host,      // host visible and coherent, mapped (uploads, small shared data)
  readback,  // host visible, coherent, preferably cached, mapped (downloads)
};

class Buffer {
 public:
  Buffer() = default;
  // `map_device`: map device memory when the device allows it (false forces the
  // staging path of upload() and download()). `extra_usage`: usage flags beyond the
  // defaults (e.g. VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT for dispatch arguments).
  Buffer(VulkanContext& ctx, std::string name, VkDeviceSize bytes, Memory memory, bool map_device = true,
         VkBufferUsageFlags extra_usage = 0);
  ~Buffer();
  Buffer(Buffer&& o) noexcept;
  Buffer& operator=(Buffer&& o) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  // Throws InputError when `bytes` exceeds what one buffer of the device may hold.
  static void check_size(const VulkanContext& ctx, const std::string& name, VkDeviceSize bytes);
  // The most one buffer of the device may hold (0: no limit known).
  static VkDeviceSize max_bytes(const VulkanContext& ctx);

  bool valid() const { return buffer_ != VK_NULL_HANDLE; }
  VkBuffer handle() const { return buffer_; }
  VkDeviceAddress address() const { return address_; }
  VkDeviceSize size() const { return size_; }  // as requested (the buffer is at least 16 bytes)
  void* mapped() const { return mapped_; }
  const std::string& name() const { return name_; }

  // Copies host data in or out: directly when mapped, else through a staging buffer
  // (in chunks of at most 64 MiB), each chunk one fenced submission.
  void upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset = 0);
  void download(void* data, VkDeviceSize bytes, VkDeviceSize offset = 0) const;
  template <typename T>
  void upload(std::span<const T> data, VkDeviceSize offset = 0) {
    upload(data.data(), data.size_bytes(), offset);
  }
  template <typename T>
  void download(std::span<T> data, VkDeviceSize offset = 0) const {
    download(data.data(), data.size_bytes(), offset);
  }

 private:
  void release();

  VulkanContext* ctx_ = nullptr;
  std::string name_;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  VkDeviceAddress address_ = 0;
  void* mapped_ = nullptr;
};

// A device buffer holding `data` (at least 16 bytes, even for an empty span).
template <typename T>
Buffer make_buffer(VulkanContext& ctx, std::string name, std::span<const T> data, bool map_device = true,
                   VkBufferUsageFlags extra_usage = 0) {
  Buffer b(ctx, std::move(name), data.size_bytes(), Memory::device, map_device, extra_usage);
  if (!data.empty()) b.upload(data);
  return b;
}

}  // namespace subcull::gpu
