#include "view/presenter.h"

#include <algorithm>
#include <cstring>

#include "common/error.h"
#include "gpu/compute_pipeline.h"

namespace subcull::view {

namespace {

using gpu::check;

constexpr std::uint64_t kAcquireTimeoutNs = 5'000'000'000ull;

struct SurfaceFormat {
  VkSurfaceFormatKHR format{};
  PixelOrder order = PixelOrder::bgra;
};

// An 8-bit BGRA or RGBA format (UNORM first: the bytes copied in are already sRGB).
SurfaceFormat choose_format(VkPhysicalDevice physical, VkSurfaceKHR surface) {
  std::uint32_t count = 0;
  check(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface, &count, nullptr), "vkGetPhysicalDeviceSurfaceFormatsKHR");
  std::vector<VkSurfaceFormatKHR> formats(count);
  check(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface, &count, formats.data()),
        "vkGetPhysicalDeviceSurfaceFormatsKHR");
  const std::pair<VkFormat, PixelOrder> wanted[] = {{VK_FORMAT_B8G8R8A8_UNORM, PixelOrder::bgra},
                                                    {VK_FORMAT_R8G8B8A8_UNORM, PixelOrder::rgba},
                                                    {VK_FORMAT_B8G8R8A8_SRGB, PixelOrder::bgra},
                                                    {VK_FORMAT_R8G8B8A8_SRGB, PixelOrder::rgba}};
  for (const auto& [vk_format, order] : wanted)
    for (const VkSurfaceFormatKHR& f : formats)
      if (f.format == vk_format && f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) return {f, order};
  throw RuntimeError("view: the window surface offers no 8-bit BGRA or RGBA format in the sRGB colour space");
}

VkPresentModeKHR choose_present_mode(VkPhysicalDevice physical, VkSurfaceKHR surface) {
  std::uint32_t count = 0;
  check(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface, &count, nullptr),
        "vkGetPhysicalDeviceSurfacePresentModesKHR");
  std::vector<VkPresentModeKHR> modes(count);
  check(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface, &count, modes.data()),
        "vkGetPhysicalDeviceSurfacePresentModesKHR");
  // Mailbox never blocks on the display; FIFO is always there.
  return std::find(modes.begin(), modes.end(), VK_PRESENT_MODE_MAILBOX_KHR) != modes.end() ? VK_PRESENT_MODE_MAILBOX_KHR
                                                                                            : VK_PRESENT_MODE_FIFO_KHR;
}

void image_barrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to,
                   VkPipelineStageFlags src_stage, VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                   VkAccessFlags dst_access) {
  VkImageMemoryBarrier b{};
  b.sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER;
  b.srcAccessMask = src_access;
  b.dstAccessMask = dst_access;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
  vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

VkSemaphore make_semaphore(VkDevice device) {
  VkSemaphoreCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO;
  VkSemaphore s = VK_NULL_HANDLE;
  check(vkCreateSemaphore(device, &ci, nullptr, &s), "vkCreateSemaphore");
  return s;
}

}  // namespace

Presenter::Presenter(gpu::VulkanContext& ctx) : ctx_(ctx), device_(ctx.device()) {
  if (ctx.surface() == VK_NULL_HANDLE) throw RuntimeError("view: the Vulkan context has no window surface");
  try {
    VkCommandPoolCreateInfo pci{};
    pci.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pci.queueFamilyIndex = ctx.queue_family();
    check(vkCreateCommandPool(device_, &pci, nullptr, &pool_), "vkCreateCommandPool");
    VkCommandBufferAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
    ai.commandPool = pool_;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    check(vkAllocateCommandBuffers(device_, &ai, &cmd_), "vkAllocateCommandBuffers");
    VkFenceCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    check(vkCreateFence(device_, &fci, nullptr, &fence_), "vkCreateFence");
    acquired_ = make_semaphore(device_);
  } catch (...) {
    release();
    throw;
  }
}

Presenter::~Presenter() { release(); }

void Presenter::release() {
  if (device_ == VK_NULL_HANDLE) return;
  vkDeviceWaitIdle(device_);
  destroy_swapchain(swapchain_);
  swapchain_ = VK_NULL_HANDLE;
  if (acquired_) vkDestroySemaphore(device_, acquired_, nullptr);
  if (fence_) vkDestroyFence(device_, fence_, nullptr);
  if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);  // frees cmd_
  acquired_ = VK_NULL_HANDLE;
  fence_ = VK_NULL_HANDLE;
  pool_ = VK_NULL_HANDLE;
  staging_ = gpu::Buffer();
  readback_ = gpu::Buffer();
  device_ = VK_NULL_HANDLE;
}

void Presenter::destroy_swapchain(VkSwapchainKHR swapchain) {
  for (VkSemaphore s : rendered_) vkDestroySemaphore(device_, s, nullptr);
  rendered_.clear();
  images_.clear();
  if (swapchain) vkDestroySwapchainKHR(device_, swapchain, nullptr);
}

void Presenter::wait_frame() {
  if (!fence_pending_) return;
  const double ns = ctx_.fence_timeout_seconds() * 1e9;
  const VkResult r = vkWaitForFences(device_, 1, &fence_, VK_TRUE, std::uint64_t(std::min(ns, 1.8e19)));
  if (r == VK_TIMEOUT) throw RuntimeError("view: the copy into the window did not finish within the fence timeout");
  check(r, "waiting for the present copy");
  check(vkResetFences(device_, 1, &fence_), "vkResetFences");
  fence_pending_ = false;
}

bool Presenter::resize(std::uint32_t width, std::uint32_t height) {
  wait_frame();
  ctx_.wait_idle();  // nothing uses the old swapchain's images or semaphores any more
  const VkSwapchainKHR old = swapchain_;
  swapchain_ = VK_NULL_HANDLE;
  destroy_swapchain(VK_NULL_HANDLE);  // its semaphores; the handle goes after the new one exists
  out_of_date_ = false;
  extent_ = {0, 0};
  try {
    if (width > 0 && height > 0) create_swapchain(width, height, old);
  } catch (...) {
    if (old) vkDestroySwapchainKHR(device_, old, nullptr);
    throw;
  }
  if (old) vkDestroySwapchainKHR(device_, old, nullptr);
  return swapchain_ != VK_NULL_HANDLE;
}

void Presenter::create_swapchain(std::uint32_t width, std::uint32_t height, VkSwapchainKHR old) {
  const VkPhysicalDevice physical = ctx_.physical_device();
  const VkSurfaceKHR surface = ctx_.surface();
  VkSurfaceCapabilitiesKHR caps{};
  check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(physical, surface, &caps), "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
  VkExtent2D extent = caps.currentExtent;
  if (extent.width == 0xFFFFFFFFu) {  // the surface follows the swapchain
    extent.width = std::clamp(width, caps.minImageExtent.width, caps.maxImageExtent.width);
    extent.height = std::clamp(height, caps.minImageExtent.height, caps.maxImageExtent.height);
  }
  if (extent.width == 0 || extent.height == 0) return;  // minimized meanwhile
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    throw RuntimeError("view: the window's swapchain images cannot be copied into (no TRANSFER_DST usage)");
  can_read_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;
  const SurfaceFormat format = choose_format(physical, surface);
  std::uint32_t count = caps.minImageCount + 1;
  if (caps.maxImageCount > 0) count = std::min(count, caps.maxImageCount);

  VkSwapchainCreateInfoKHR ci{};
  ci.sType = VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR;
  ci.surface = surface;
  ci.minImageCount = count;
  ci.imageFormat = format.format.format;
  ci.imageColorSpace = format.format.colorSpace;
  ci.imageExtent = extent;
  ci.imageArrayLayers = 1;
  ci.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  if (can_read_) ci.imageUsage |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  ci.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  ci.preTransform = caps.currentTransform;
  ci.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  if (!(caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR))
    for (std::uint32_t bit = 1; bit <= caps.supportedCompositeAlpha; bit <<= 1)
      if (caps.supportedCompositeAlpha & bit) {
        ci.compositeAlpha = VkCompositeAlphaFlagBitsKHR(bit);
        break;
      }
  ci.presentMode = choose_present_mode(physical, surface);
  ci.clipped = VK_TRUE;
  ci.oldSwapchain = old;
  VkSwapchainKHR created = VK_NULL_HANDLE;
  check(vkCreateSwapchainKHR(device_, &ci, nullptr, &created), "vkCreateSwapchainKHR");
  swapchain_ = created;
  format_ = format.format.format;
  order_ = format.order;
  extent_ = extent;

  std::uint32_t n = 0;
  check(vkGetSwapchainImagesKHR(device_, swapchain_, &n, nullptr), "vkGetSwapchainImagesKHR");
  images_.resize(n);
  check(vkGetSwapchainImagesKHR(device_, swapchain_, &n, images_.data()), "vkGetSwapchainImagesKHR");
  for (std::uint32_t i = 0; i < n; ++i) rendered_.push_back(make_semaphore(device_));

  const VkDeviceSize bytes = VkDeviceSize(extent.width) * extent.height * 4;
  if (staging_.size() != bytes) {
    staging_ = gpu::Buffer(ctx_, "view staging", bytes, gpu::Memory::host);
    readback_ = gpu::Buffer(ctx_, "view readback", bytes, gpu::Memory::readback);
  }
}

Presenter::Shown Presenter::show(const Image& image, bool read_back) {
  if (!swapchain_ || out_of_date_) return Shown::no;
  if (image.width != extent_.width || image.height != extent_.height)
    throw RuntimeError("view: the image to show is not the swapchain's size");
  wait_frame();  // the staging buffer and the command buffer are free again

  std::uint32_t index = 0;
  VkResult r = vkAcquireNextImageKHR(device_, swapchain_, kAcquireTimeoutNs, acquired_, VK_NULL_HANDLE, &index);
  if (r == VK_ERROR_OUT_OF_DATE_KHR) {
    out_of_date_ = true;
    return Shown::no;
  }
  if (r == VK_TIMEOUT || r == VK_NOT_READY) return Shown::no;
  if (r == VK_SUBOPTIMAL_KHR)
    out_of_date_ = true;  // shown this once, recreated before the next
  else
    check(r, "vkAcquireNextImageKHR");

  const std::span<std::uint8_t> bytes(static_cast<std::uint8_t*>(staging_.mapped()), staging_.size());
  tone_map(image, bytes, order_);

  const VkImage target = images_[index];
  const bool read_image = read_back && can_read_;
  check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
  VkCommandBufferBeginInfo bi{};
  bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  // The whole image is overwritten: its old contents may go (UNDEFINED). The source
  // stage is the one the acquire semaphore is waited at, so the transition follows it.
  image_barrier(cmd_, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                VK_PIPELINE_STAGE_TRANSFER_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {extent_.width, extent_.height, 1};
  vkCmdCopyBufferToImage(cmd_, staging_.handle(), target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
  if (read_image) {
    image_barrier(cmd_, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                  VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                  VK_ACCESS_TRANSFER_READ_BIT);
    vkCmdCopyImageToBuffer(cmd_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.handle(), 1, &region);
    gpu::memory_barrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                        VK_ACCESS_HOST_READ_BIT);
    image_barrier(cmd_, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                  VK_PIPELINE_STAGE_TRANSFER_BIT, 0, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
  } else {
    image_barrier(cmd_, target, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                  VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT,
                  0);
  }
  check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");

  const VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;
  VkSubmitInfo si{};
  si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  si.waitSemaphoreCount = 1;
  si.pWaitSemaphores = &acquired_;
  si.pWaitDstStageMask = &wait_stage;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  si.signalSemaphoreCount = 1;
  si.pSignalSemaphores = &rendered_[index];
  check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit (present copy)");
  fence_pending_ = true;

  VkPresentInfoKHR pi{};
  pi.sType = VK_STRUCTURE_TYPE_PRESENT_INFO_KHR;
  pi.waitSemaphoreCount = 1;
  pi.pWaitSemaphores = &rendered_[index];
  pi.swapchainCount = 1;
  pi.pSwapchains = &swapchain_;
  pi.pImageIndices = &index;
  r = vkQueuePresentKHR(ctx_.queue(), &pi);
  if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR)
    out_of_date_ = true;
  else
    check(r, "vkQueuePresentKHR");

  if (read_back) {
    wait_frame();
    shown_rgba_.resize(bytes.size());
    if (read_image)
      readback_.download(shown_rgba_.data(), shown_rgba_.size());
    else
      std::memcpy(shown_rgba_.data(), bytes.data(), bytes.size());
    if (order_ == PixelOrder::bgra)
      for (std::size_t i = 0; i < shown_rgba_.size(); i += 4) std::swap(shown_rgba_[i], shown_rgba_[i + 2]);
  }
  return Shown::yes;
}

}  // namespace subcull::view
