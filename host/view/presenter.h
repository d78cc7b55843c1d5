// presenter.h: the window's swapchain, and showing an image in it: the image is
// tone-mapped on the host into a mapped staging buffer and copied into the acquired
// swapchain image (vkCmdCopyBufferToImage: the bytes land as they are, so a UNORM and
// an SRGB swapchain format show the same sRGB-encoded bytes), then presented. One frame
// in flight: a fence guards the staging buffer and the command buffer; the image is
// acquired with one semaphore and presented after a per-image one.
//
// The swapchain is recreated when the framebuffer size changes, and when acquire or
// present reports VK_ERROR_OUT_OF_DATE_KHR or VK_SUBOPTIMAL_KHR; a 0 x 0 framebuffer
// (minimized) has none, and nothing is shown.
#pragma once
#include <cstdint>
#include <vector>

#include <vulkan/vulkan.h>

#include "gpu/buffer.h"
#include "gpu/vulkan_context.h"
#include "io/image_io.h"
#include "view/tone_map.h"

namespace subcull::view {

class Presenter {
 public:
  // ctx.surface() must be set, and its queue present to it (VulkanContext with
  // create_surface and VK_KHR_swapchain).
  explicit Presenter(gpu::VulkanContext& ctx);
  ~Presenter();
  Presenter(const Presenter&) = delete;
  Presenter& operator=(const Presenter&) = delete;

  // Makes the swapchain fit a framebuffer of this size (the surface may choose the
  // extent); false for 0 x 0, then there is no swapchain until the next resize.
  bool resize(std::uint32_t width, std::uint32_t height);
  bool has_swapchain() const { return swapchain_ != VK_NULL_HANDLE; }
  // The swapchain must be recreated (resize() with the framebuffer size) before the
  // next present.
  bool out_of_date() const { return out_of_date_; }
  VkExtent2D extent() const { return extent_; }
  VkFormat format() const { return format_; }

  enum class Shown { yes, no };
  // Shows `image` (extent() in size). Shown::no when the swapchain turned out of date
  // or no image came within the timeout: call resize() and show the frame again.
  // With `read_back`, afterwards shown_rgba() holds the bytes of the swapchain image
  // as they were presented (read back from it when its usage allows, else the bytes
  // copied into it), as RGBA rows top down.
  Shown show(const Image& image, bool read_back = false);
  const std::vector<std::uint8_t>& shown_rgba() const { return shown_rgba_; }
  bool reads_swapchain() const { return can_read_; }

 private:
  void create_swapchain(std::uint32_t width, std::uint32_t height, VkSwapchainKHR old);
  void release();
  void destroy_swapchain(VkSwapchainKHR swapchain);
  void wait_frame();

  gpu::VulkanContext& ctx_;
  VkDevice device_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  bool fence_pending_ = false;
  VkSemaphore acquired_ = VK_NULL_HANDLE;

  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  std::vector<VkImage> images_;
  std::vector<VkSemaphore> rendered_;  // per swapchain image, waited on by the present
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  PixelOrder order_ = PixelOrder::bgra;
  VkExtent2D extent_{0, 0};
  bool can_read_ = false;
  bool out_of_date_ = false;

  gpu::Buffer staging_, readback_;
  std::vector<std::uint8_t> shown_rgba_;
};

}  // namespace subcull::view
