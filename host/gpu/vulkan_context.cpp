// vulkan_context.cpp: instance, validation, device choice, queue and fenced submissions.
#include "gpu/vulkan_context.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>

#include <sys/resource.h>

#include "common/error.h"
#include "common/text.h"

namespace subcull::gpu {

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr std::size_t kMaxKeptMessages = 200;

std::string version_string(std::uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
         std::to_string(VK_API_VERSION_PATCH(v));
}

bool has_layer(const char* name) {
  std::uint32_t count = 0;
  if (vkEnumerateInstanceLayerProperties(&count, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(count);
  if (vkEnumerateInstanceLayerProperties(&count, layers.data()) != VK_SUCCESS) return false;
  for (const VkLayerProperties& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

bool has_instance_extension(const char* layer, const char* name) {
  std::uint32_t count = 0;
  if (vkEnumerateInstanceExtensionProperties(layer, &count, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> exts(count);
  if (vkEnumerateInstanceExtensionProperties(layer, &count, exts.data()) != VK_SUCCESS) return false;
  for (const VkExtensionProperties& e : exts)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

// A driver that cannot map its code or memory reports itself as missing: under an
// address-space limit, say so.
std::string address_space_note() {
  rlimit limit{};
  if (getrlimit(RLIMIT_AS, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return "";
  return "; the address space is limited to " + mib_string(std::uint64_t(limit.rlim_cur)) +
         " MiB (ulimit -v), which may be too little for the driver to start";
}

[[noreturn]] void throw_no_device(const std::string& detail) {
  throw RuntimeError(
      "no Vulkan device/driver: " + detail +
      " (install a Vulkan driver, e.g. mesa-vulkan-drivers for the CPU driver lavapipe, and check "
      "VK_ICD_FILENAMES / VK_DRIVER_FILES)" + address_space_note());
}

// Creates a bare instance (no layers) for enumeration; maps "no driver" to
// RuntimeError.
VkInstance create_bare_instance() {
  std::uint32_t loader_version = VK_API_VERSION_1_0;
  vkEnumerateInstanceVersion(&loader_version);
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "subcull";
  app.apiVersion = loader_version >= VK_API_VERSION_1_3 ? VK_API_VERSION_1_3 : VK_API_VERSION_1_2;
  VkInstanceCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  ci.pApplicationInfo = &app;
  VkInstance instance = VK_NULL_HANDLE;
  const VkResult r = vkCreateInstance(&ci, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
    throw_no_device(std::string("vkCreateInstance failed with ") + result_name(r));
  check(r, "vkCreateInstance");
  return instance;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance instance) {
  std::uint32_t count = 0;
  VkResult r = vkEnumeratePhysicalDevices(instance, &count, nullptr);
  if (r == VK_ERROR_INITIALIZATION_FAILED) throw_no_device("vkEnumeratePhysicalDevices failed");
  check(r, "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> devices(count);
  if (count) check(vkEnumeratePhysicalDevices(instance, &count, devices.data()), "vkEnumeratePhysicalDevices");
  devices.resize(count);
  return devices;
}

std::uint32_t compute_queue_family(VkPhysicalDevice device) {
  std::uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, families.data());
  for (std::uint32_t i = 0; i < count; ++i)
    if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return i;
  return UINT32_MAX;
}

// The first queue family that computes and presents to `surface`; UINT32_MAX when none.
std::uint32_t present_queue_family(VkPhysicalDevice device, VkSurfaceKHR surface) {
  std::uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &count, families.data());
  for (std::uint32_t i = 0; i < count; ++i) {
    VkBool32 present = VK_FALSE;
    if ((families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) &&
        vkGetPhysicalDeviceSurfaceSupportKHR(device, i, surface, &present) == VK_SUCCESS && present)
      return i;
  }
  return UINT32_MAX;
}

// The first of `names` the device lacks; empty when it has them all.
std::string missing_device_extension(VkPhysicalDevice device, const std::vector<std::string>& names) {
  std::uint32_t count = 0;
  std::vector<VkExtensionProperties> exts;
  if (vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr) == VK_SUCCESS) {
    exts.resize(count);
    if (vkEnumerateDeviceExtensionProperties(device, nullptr, &count, exts.data()) != VK_SUCCESS) exts.clear();
    exts.resize(std::min<std::size_t>(exts.size(), count));
  }
  for (const std::string& n : names)
    if (std::none_of(exts.begin(), exts.end(), [&](const VkExtensionProperties& e) { return n == e.extensionName; }))
      return n;
  return "";
}

DeviceInfo describe_device(VkPhysicalDevice device, std::uint32_t index) {
  DeviceInfo info;
  info.index = index;
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(device, &props);
  info.name = props.deviceName;
  info.type = props.deviceType;
  info.api_version = props.apiVersion;
  if (props.apiVersion < VK_API_VERSION_1_2) {
    info.why_not = "Vulkan " + version_string(props.apiVersion) + " < 1.2";
    return info;
  }
  VkPhysicalDeviceVulkan12Properties p12{};
  p12.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_PROPERTIES;
  VkPhysicalDeviceProperties2 p2{};
  p2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  p2.pNext = &p12;
  vkGetPhysicalDeviceProperties2(device, &p2);
  info.driver = std::string(p12.driverName) + " " + p12.driverInfo;
  VkPhysicalDeviceVulkan12Features f12{};
  f12.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES;
  VkPhysicalDeviceFeatures2 f2{};
  f2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2;
  f2.pNext = &f12;
  vkGetPhysicalDeviceFeatures2(device, &f2);
  if (compute_queue_family(device) == UINT32_MAX) {
    info.why_not = "no compute queue";
  } else if (!f12.bufferDeviceAddress) {
    info.why_not = "no bufferDeviceAddress";
  } else {
    info.suitable = true;
  }
  return info;
}

}  // namespace

const char* result_name(VkResult result) {
  switch (result) {
#define SC_CASE(x) \
  case x:          \
    return #x;
    SC_CASE(VK_SUCCESS)
    SC_CASE(VK_NOT_READY)
    SC_CASE(VK_TIMEOUT)
    SC_CASE(VK_INCOMPLETE)
    SC_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    SC_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    SC_CASE(VK_ERROR_INITIALIZATION_FAILED)
    SC_CASE(VK_ERROR_DEVICE_LOST)
    SC_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    SC_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    SC_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    SC_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    SC_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    SC_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    SC_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    SC_CASE(VK_ERROR_FRAGMENTED_POOL)
    SC_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    SC_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    SC_CASE(VK_ERROR_FRAGMENTATION)
    SC_CASE(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
    SC_CASE(VK_PIPELINE_COMPILE_REQUIRED)
    SC_CASE(VK_ERROR_UNKNOWN)
#undef SC_CASE
    default:
      return "VkResult(unknown)";
  }
}

void check(VkResult result, const char* what) {
  if (result == VK_SUCCESS) return;
  throw RuntimeError(std::string(what) + " failed: " + result_name(result) + " (" +
                     std::to_string(static_cast<int>(result)) + ")");
}

std::string DeviceInfo::type_name() const {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
  }
}

std::vector<DeviceInfo> list_devices() {
  VkInstance instance = create_bare_instance();
  std::vector<DeviceInfo> out;
  try {
    const std::vector<VkPhysicalDevice> devices = physical_devices(instance);
    for (std::uint32_t i = 0; i < devices.size(); ++i) out.push_back(describe_device(devices[i], i));
  } catch (...) {
    vkDestroyInstance(instance, nullptr);
    throw;
  }
  vkDestroyInstance(instance, nullptr);
  if (out.empty()) throw_no_device("the Vulkan loader found no physical device");
  return out;
}

// ---- VulkanContext ---------------------------------------------------------------

VulkanContext::VulkanContext(const ContextOptions& options)
    : options_(options), timeout_seconds_(options.fence_timeout_seconds), messages_(std::make_unique<Messages>()) {
  messages_->print = options.print_messages;
  try {
    create_instance();
    choose_device();
    create_device();
  } catch (...) {
    destroy();
    throw;
  }
}

VulkanContext::~VulkanContext() { destroy(); }

VKAPI_ATTR VkBool32 VKAPI_CALL VulkanContext::debug_callback(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT /*types*/,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  auto* m = static_cast<Messages*>(user);
  const bool error = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) != 0;
  const bool warning = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) != 0;
  if (!error && !warning) return VK_FALSE;
  (error ? m->errors : m->warnings).fetch_add(1);
  std::string text = std::string(error ? "vulkan error: " : "vulkan warning: ") +
                     (data && data->pMessage ? data->pMessage : "(no message)");
  if (m->print) std::fprintf(stderr, "%s\n", text.c_str());
  std::lock_guard<std::mutex> lock(m->mutex);
  if (m->text.size() < kMaxKeptMessages) m->text.push_back(std::move(text));
  return VK_FALSE;
}

std::vector<std::string> VulkanContext::validation_messages() const {
  std::lock_guard<std::mutex> lock(messages_->mutex);
  return messages_->text;
}

void VulkanContext::clear_messages() {
  std::lock_guard<std::mutex> lock(messages_->mutex);
  messages_->text.clear();
  messages_->errors = 0;
  messages_->warnings = 0;
}

void VulkanContext::create_instance() {
  std::uint32_t loader_version = VK_API_VERSION_1_0;
  vkEnumerateInstanceVersion(&loader_version);
  if (loader_version < VK_API_VERSION_1_2)
    throw_no_device("the Vulkan loader supports only Vulkan " + version_string(loader_version) + " (1.2 needed)");

  std::vector<const char*> layers, extensions;
  bool validation = options_.validation;
  if (validation && !has_layer(kValidationLayer)) {
    if (options_.require_validation)
      throw RuntimeError(std::string("Vulkan validation requested but the layer ") + kValidationLayer +
                         " is not installed (package vulkan-validationlayers)");
    std::fprintf(stderr, "warning: %s not installed; running without validation\n", kValidationLayer);
    validation = false;
  }
  const bool debug_utils = validation && (has_instance_extension(nullptr, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) ||
                                          has_instance_extension(kValidationLayer, VK_EXT_DEBUG_UTILS_EXTENSION_NAME));
  const bool features_ext = validation && options_.sync_validation &&
                            has_instance_extension(kValidationLayer, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
  if (validation) layers.push_back(kValidationLayer);
  if (debug_utils) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  if (features_ext) extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
  for (const std::string& e : options_.instance_extensions) {
    if (!has_instance_extension(nullptr, e.c_str()))
      throw RuntimeError("the Vulkan instance lacks the extension " + e + " (needed for the window)");
    extensions.push_back(e.c_str());
  }

  VkApplicationInfo app{};

  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "subcull";
  app.pEngineName = "subcull";
  app.apiVersion = loader_version >= VK_API_VERSION_1_3 ? VK_API_VERSION_1_3 : VK_API_VERSION_1_2;

  VkDebugUtilsMessengerCreateInfoEXT messenger_info{};

  messenger_info.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = &VulkanContext::debug_callback;
  messenger_info.pUserData = messages_.get();

  const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{};
  features.sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT;
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;

  VkInstanceCreateInfo ci{};

  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  // The messenger in pNext also reports on vkCreateInstance / vkDestroyInstance.
  const void** tail = &ci.pNext;
  if (debug_utils) {
    *tail = &messenger_info;
    tail = const_cast<const void**>(&messenger_info.pNext);
  }
  if (features_ext) *tail = &features;

  const VkResult r = vkCreateInstance(&ci, nullptr, &instance_);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED) {
    instance_ = VK_NULL_HANDLE;
    throw_no_device(std::string("vkCreateInstance failed with ") + result_name(r));
  }
  check(r, "vkCreateInstance");

  if (debug_utils) {
    messenger_info.pNext = nullptr;
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) throw RuntimeError("vkCreateDebugUtilsMessengerEXT not found");
    check(create(instance_, &messenger_info, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
  }
  if (options_.create_surface) {
    surface_ = options_.create_surface(instance_);
    if (surface_ == VK_NULL_HANDLE) throw RuntimeError("could not create the window's Vulkan surface");
  }
}

void VulkanContext::choose_device() {
  const std::vector<VkPhysicalDevice> devices = physical_devices(instance_);
  if (devices.empty()) throw_no_device("the Vulkan loader found no physical device");
  std::vector<DeviceInfo> infos;
  for (std::uint32_t i = 0; i < devices.size(); ++i) infos.push_back(describe_device(devices[i], i));
  // Presenting: a device that cannot is not chosen; why, for the error below.
  std::vector<std::string> cannot_present(devices.size());
  for (std::uint32_t i = 0; i < devices.size(); ++i) {
    if (!infos[i].suitable) continue;
    const std::string missing = missing_device_extension(devices[i], options_.device_extensions);
    if (!missing.empty())
      cannot_present[i] = "no " + missing;
    else if (surface_ && present_queue_family(devices[i], surface_) == UINT32_MAX)
      cannot_present[i] = "no queue family can compute and present to the window surface";
  }

  int chosen = -1;
  if (options_.device_index >= 0) {
    if (options_.device_index >= static_cast<int>(devices.size()))
      throw InputError("Vulkan device index " + std::to_string(options_.device_index) + " out of range (" +
                       std::to_string(devices.size()) + " devices)");
    const DeviceInfo& d = infos[static_cast<std::size_t>(options_.device_index)];
    if (!d.suitable) throw InputError("Vulkan device " + std::to_string(d.index) + " (" + d.name + ") unusable: " + d.why_not);
    if (!cannot_present[d.index].empty())
      throw RuntimeError("Vulkan device " + std::to_string(d.index) + " (" + d.name +
                         ") cannot present to the window: " + cannot_present[d.index]);
    chosen = options_.device_index;
  } else {
    auto usable = [&](const DeviceInfo& d) { return d.suitable && cannot_present[d.index].empty(); };
    for (const DeviceInfo& d : infos)
      if (usable(d) && d.type == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU) {
        chosen = static_cast<int>(d.index);
        break;
      }
    if (chosen < 0)
      for (const DeviceInfo& d : infos)
        if (usable(d)) {
          chosen = static_cast<int>(d.index);
          break;
        }
    if (chosen < 0 && std::any_of(infos.begin(), infos.end(), [](const DeviceInfo& d) { return d.suitable; })) {
      std::string why;
      for (const DeviceInfo& d : infos)
        if (d.suitable) why += (why.empty() ? "" : "; ") + d.name + ": " + cannot_present[d.index];
      throw RuntimeError("no Vulkan device can present to the window (" + why + ")");
    }
  }
  if (chosen < 0) {
    std::string why;
    for (const DeviceInfo& d : infos) why += (why.empty() ? "" : "; ") + d.name + ": " + d.why_not;
    throw_no_device("no suitable device (" + why + ")");
  }
  physical_ = devices[static_cast<std::size_t>(chosen)];
  info_ = infos[static_cast<std::size_t>(chosen)];
}

void VulkanContext::create_device() {
  queue_family_ = surface_ ? present_queue_family(physical_, surface_) : compute_queue_family(physical_);

  VkPhysicalDeviceVulkan11Properties p11{};

  p11.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_PROPERTIES;
  VkPhysicalDeviceVulkan12Properties p12{};
  p12.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_PROPERTIES;
  VkPhysicalDeviceVulkan13Properties p13{};
  p13.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_PROPERTIES;
  p11.pNext = &p12;
  const bool v13 = info_.api_version >= VK_API_VERSION_1_3;
  if (v13) p12.pNext = &p13;
  VkPhysicalDeviceProperties2 props{};
  props.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  props.pNext = &p11;
  vkGetPhysicalDeviceProperties2(physical_, &props);

  VkPhysicalDeviceVulkan12Features f12{};

  f12.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES;
  VkPhysicalDeviceFeatures2 available{};
  available.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2;
  available.pNext = &f12;
  vkGetPhysicalDeviceFeatures2(physical_, &available);

  std::uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, families.data());

  DeviceFeatures& f = features_;
  f.float64 = available.features.shaderFloat64;
  f.int64 = available.features.shaderInt64;
  f.int64_atomics = f.int64 && f12.shaderBufferInt64Atomics;
  f.fp32_nan_preserve = p12.shaderSignedZeroInfNanPreserveFloat32;
  f.subgroup_arithmetic = (p11.subgroupSupportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                          (p11.subgroupSupportedOperations & VK_SUBGROUP_FEATURE_BASIC_BIT) &&
                          (p11.subgroupSupportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  f.subgroup_size = p11.subgroupSize;
  f.timestamp_valid_bits = families[queue_family_].timestampValidBits;  // 0: no timestamps
  f.timestamp_period_ns = props.properties.limits.timestampPeriod;
  f.max_allocation_bytes = p11.maxMemoryAllocationSize;
  f.max_buffer_bytes = v13 ? std::min<VkDeviceSize>(p13.maxBufferSize, p11.maxMemoryAllocationSize)
                           : p11.maxMemoryAllocationSize;
  f.max_storage_range = props.properties.limits.maxStorageBufferRange;
  f.max_texel_buffer_elements = props.properties.limits.maxTexelBufferElements;
  f.max_group_count_x = props.properties.limits.maxComputeWorkGroupCount[0];

  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_);
  const VkMemoryPropertyFlags mappable = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                         VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  const bool unified = info_.type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU || info_.type == VK_PHYSICAL_DEVICE_TYPE_CPU;
  f.device_local_mappable = unified && find_memory_type(~0u, mappable) != UINT32_MAX;

  // Enable what the kernels use, where present.
  VkPhysicalDeviceVulkan12Features e12{};
  e12.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES;
  e12.bufferDeviceAddress = VK_TRUE;
  e12.shaderBufferInt64Atomics = f.int64_atomics ? VK_TRUE : VK_FALSE;
  VkPhysicalDeviceFeatures2 enable{};
  enable.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2;
  enable.pNext = &e12;
  enable.features.shaderFloat64 = f.float64 ? VK_TRUE : VK_FALSE;
  enable.features.shaderInt64 = f.int64 ? VK_TRUE : VK_FALSE;

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{};
  qci.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  qci.queueFamilyIndex = queue_family_;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{};
  dci.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  dci.pNext = &enable;
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  std::vector<const char*> device_extensions;
  for (const std::string& e : options_.device_extensions) device_extensions.push_back(e.c_str());
  dci.enabledExtensionCount = static_cast<std::uint32_t>(device_extensions.size());
  dci.ppEnabledExtensionNames = device_extensions.data();
  check(vkCreateDevice(physical_, &dci, nullptr, &device_), "vkCreateDevice");
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

  VkCommandPoolCreateInfo pci{};

  pci.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  pci.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pci.queueFamilyIndex = queue_family_;
  check(vkCreateCommandPool(device_, &pci, nullptr, &pool_), "vkCreateCommandPool");
}

std::uint32_t VulkanContext::find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags required,
                                              VkMemoryPropertyFlags preferred) const {
  std::uint32_t best = UINT32_MAX;
  int best_score = -1;
  for (std::uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const VkMemoryPropertyFlags flags = memory_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    const int score = std::popcount(static_cast<std::uint32_t>(flags & preferred));
    if (score > best_score) best = i, best_score = score;
  }
  return best;
}

void VulkanContext::reap_pending(bool wait) {
  if (pending_.empty() || device_ == VK_NULL_HANDLE) return;
  if (wait) vkDeviceWaitIdle(device_);
  std::vector<Pending> still;
  for (const Pending& p : pending_) {
    if (wait || vkGetFenceStatus(device_, p.fence) != VK_NOT_READY) {
      vkDestroyFence(device_, p.fence, nullptr);
      vkFreeCommandBuffers(device_, pool_, 1, &p.cmd);
    } else {
      still.push_back(p);
    }
  }
  pending_ = std::move(still);
}

bool VulkanContext::has_pending() {
  reap_pending(false);
  return !pending_.empty();
}

void VulkanContext::wait_idle() {
  if (device_ == VK_NULL_HANDLE) return;
  vkDeviceWaitIdle(device_);
  reap_pending(true);
}

std::uint64_t VulkanContext::timeout_ns() const {
  const double ns = std::max(0.0, timeout_seconds_) * 1e9;
  return ns >= 1.8e19 ? UINT64_MAX : static_cast<std::uint64_t>(ns);
}

void VulkanContext::finish_pending() {
  reap_pending(false);
  if (pending_.empty()) return;
  std::vector<VkFence> fences;
  for (const Pending& p : pending_) fences.push_back(p.fence);
  const VkResult r =
      vkWaitForFences(device_, static_cast<std::uint32_t>(fences.size()), fences.data(), VK_TRUE, timeout_ns());
  if (r == VK_TIMEOUT)
    throw RuntimeError("GPU work that timed out earlier is still running after another " +
                       std::to_string(timeout_seconds_) + " s");
  check(r, "waiting for GPU work that timed out earlier");
  reap_pending(false);
}

void VulkanContext::submit_and_wait(const char* what, const std::function<void(VkCommandBuffer)>& record) {
  finish_pending();
  VkCommandBufferAllocateInfo ai{};
  ai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(device_, &ai, &cmd), "vkAllocateCommandBuffers");
  VkFence fence = VK_NULL_HANDLE;
  try {
    VkCommandBufferBeginInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer");
    record(cmd);
    check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
    VkFenceCreateInfo fci{};
    fci.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
    check(vkCreateFence(device_, &fci, nullptr, &fence), "vkCreateFence");
    VkSubmitInfo si{};
    si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    check(vkQueueSubmit(queue_, 1, &si, fence), what);
  } catch (...) {
    if (fence) vkDestroyFence(device_, fence, nullptr);
    vkFreeCommandBuffers(device_, pool_, 1, &cmd);
    throw;
  }

  const VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, timeout_ns());
  if (r == VK_SUCCESS) {
    vkDestroyFence(device_, fence, nullptr);
    vkFreeCommandBuffers(device_, pool_, 1, &cmd);
    return;
  }
  pending_.push_back({fence, cmd});  // still owned by the queue: released once it finishes
  if (r == VK_TIMEOUT) {
    std::ostringstream msg;
    msg << "GPU work '" << what << "' did not finish within " << timeout_seconds_
        << " s (the fence timeout): the device may hang or the dispatch is too large";
    throw RuntimeError(msg.str());
  }
  check(r, (std::string("waiting for GPU work '") + what + "'").c_str());
}

std::string VulkanContext::describe() const {
  std::string s = info_.name + " (" + info_.type_name() + ", Vulkan " + version_string(info_.api_version);
  if (!info_.driver.empty()) s += ", " + info_.driver;
  return s + ")";
}

void VulkanContext::destroy() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    reap_pending(true);
    if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
    vkDestroyDevice(device_, nullptr);
  }
  pool_ = VK_NULL_HANDLE;
  device_ = VK_NULL_HANDLE;
  if (surface_) vkDestroySurfaceKHR(instance_, surface_, nullptr);
  surface_ = VK_NULL_HANDLE;
  if (messenger_) {
    auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy_messenger) destroy_messenger(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
  instance_ = VK_NULL_HANDLE;
}

}  // namespace subcull::gpu
