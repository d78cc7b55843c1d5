// vulkan_context.h: the Vulkan instance, device and queue every GPU stage works with.
//
// One VulkanContext per process is the normal use: an instance (with the Khronos
// validation layer and a debug messenger that counts errors and warnings, when asked),
// one physical device (a discrete GPU when there is one, else the first suitable one,
// or an explicit index), one compute queue, a command pool and one-shot submissions
// that wait on a fence with a timeout, so a hung dispatch becomes a RuntimeError
// instead of a hung process.
//
// Requirements on the device: Vulkan 1.2, a compute queue and bufferDeviceAddress
// (every buffer is passed to the kernels by address). Optional features (doubles,
// 64-bit atomics, fp32 NaN/Inf preservation, subgroup arithmetic, timestamps) are
// enabled when present and reported in features().
//
// Not thread-safe: use a context from one thread at a time.
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

namespace subcull::gpu {

struct ContextOptions {
  // Enable VK_LAYER_KHRONOS_validation and a debug messenger (tests always do).
  bool validation = false;
  // With validation: a missing layer is an error (else a warning on stderr).
  bool require_validation = true;
  // Also enable the layer's synchronization validation (missing barriers, hazards).
  bool sync_validation = true;
  // Print every validation message to stderr as it arrives.
  bool print_messages = true;
  // Physical device index as list_devices() numbers them; -1 chooses.
  int device_index = -1;
  // How long a submission may run before it is reported as hung.
  double fence_timeout_seconds = 120.0;
  // Presenting to a window (the viewer); all empty: the compute-only context.
  // Instance extensions to enable (e.g. glfwGetRequiredInstanceExtensions()) and device
  // extensions the device must have (e.g. VK_KHR_swapchain); a device without them
  // is not chosen.
  std::vector<std::string> instance_extensions;
  std::vector<std::string> device_extensions;
  // Called once the instance exists, before the device is chosen: makes the window
  // surface (the context owns it from then on and destroys it before the instance).
  // The queue is then one that can compute and present to it; a device without such
  // a queue family is not chosen, and when none has one (or the one named by
  // device_index has none) the constructor throws RuntimeError "... cannot present
  // to the window ...".
  std::function<VkSurfaceKHR(VkInstance)> create_surface;
};

struct DeviceInfo {
  std::uint32_t index = 0;
  std::string name;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  std::uint32_t api_version = 0;
  std::string driver;     // driver name and info, when the device reports them
  bool suitable = false;  // Vulkan 1.2, a compute queue, bufferDeviceAddress
  std::string why_not;    // when not suitable
  std::string type_name() const;
};

// Every physical device of every installed driver (creates a short-lived instance).
// Throws RuntimeError "no Vulkan device/driver: ..." when there is none.
std::vector<DeviceInfo> list_devices();

// What the chosen device offers, and the limits the host code checks against.
struct DeviceFeatures {
  bool float64 = false;             // shaderFloat64
  bool int64 = false;               // shaderInt64
  bool int64_atomics = false;       // shaderBufferInt64Atomics
  bool fp32_nan_preserve = false;   // shaderSignedZeroInfNanPreserveFloat32
  bool subgroup_arithmetic = false; // subgroup arithmetic in compute shaders
  std::uint32_t subgroup_size = 1;
  std::uint32_t timestamp_valid_bits = 0;  // 0: no timestamps on the queue
  double timestamp_period_ns = 1.0;
  // The largest buffer (and single allocation) the device allows.
  VkDeviceSize max_allocation_bytes = 0;  // maxMemoryAllocationSize
  VkDeviceSize max_buffer_bytes = 0;      // maxBufferSize (Vulkan 1.3), else the allocation limit
  VkDeviceSize max_storage_range = 0;     // maxStorageBufferRange (descriptors only)
  std::uint32_t max_texel_buffer_elements = 0;  // maxTexelBufferElements (texel_buffers.h)
  std::uint32_t max_group_count_x = 65535;
  // Device-local memory is also host visible and coherent (an integrated GPU or a
  // CPU driver): buffers can be written without staging copies.
  bool device_local_mappable = false;
};

class VulkanContext {
 public:
  explicit VulkanContext(const ContextOptions& options = {});
  ~VulkanContext();
  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  std::uint32_t queue_family() const { return queue_family_; }
  const DeviceInfo& device_info() const { return info_; }
  const DeviceFeatures& features() const { return features_; }
  const VkPhysicalDeviceMemoryProperties& memory_properties() const { return memory_; }
  const ContextOptions& options() const { return options_; }
  // The window surface made by options().create_surface, or VK_NULL_HANDLE.
  VkSurfaceKHR surface() const { return surface_; }

  // A memory type index with all of `required` (and as many of `preferred` as one
  // offers) among `type_bits`; UINT32_MAX when none.
  std::uint32_t find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                 VkMemoryPropertyFlags preferred = 0) const;

  // Records commands into a fresh primary command buffer, submits it and waits for
  // it with the fence timeout. Timeout: RuntimeError naming `what`; the work stays
  // tracked as pending (see has_pending()). Device lost: RuntimeError.
  void submit_and_wait(const char* what, const std::function<void(VkCommandBuffer)>& record);
  double fence_timeout_seconds() const { return timeout_seconds_; }
  void set_fence_timeout_seconds(double seconds) { timeout_seconds_ = seconds; }
  // Work that timed out and may still run: resources it uses must outlive it.
  bool has_pending();
  // Waits (with the fence timeout) for work that timed out before, so its buffers can
  // be reused; throws RuntimeError if it is still running. submit_and_wait() and
  // mapped transfers call it.
  void finish_pending();
  // Waits (without timeout) for all queued work and releases what timed out.
  void wait_idle();

  // Validation messages since creation or clear_messages(). Counts are of the
  // debug messenger's error and warning severities (all message types).
  std::uint32_t validation_errors() const { return messages_->errors.load(); }
  std::uint32_t validation_warnings() const { return messages_->warnings.load(); }
  std::vector<std::string> validation_messages() const;
  void clear_messages();
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }

  // One line: device name, type, API version, driver.
  std::string describe() const;

 private:
  struct Messages {
    std::atomic<std::uint32_t> errors{0}, warnings{0};
    mutable std::mutex mutex;
    std::vector<std::string> text;  // the first kMaxKept messages
    bool print = true;
  };
  struct Pending {
    VkFence fence;
    VkCommandBuffer cmd;
  };
  static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(
      VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
      const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);
  void create_instance();
  void choose_device();
  void create_device();
  void reap_pending(bool wait);
  void destroy();

  ContextOptions options_;
  std::uint64_t timeout_ns() const;
  double timeout_seconds_ = 120.0;
  std::unique_ptr<Messages> messages_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  std::uint32_t queue_family_ = 0;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  DeviceInfo info_;
  DeviceFeatures features_;
  VkPhysicalDeviceMemoryProperties memory_{};
  std::vector<Pending> pending_;
};

// Throws RuntimeError "<what>: <VkResult name>" unless result is VK_SUCCESS.
void check(VkResult result, const char* what);
const char* result_name(VkResult result);

}  // namespace subcull::gpu
