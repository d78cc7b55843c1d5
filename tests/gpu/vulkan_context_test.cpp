// vulkan_context_test.cpp: the Vulkan layer: device listing and choice, validation
// counting, buffer limits and transfers, dispatch grids, the fence timeout, and the
// error when there is no Vulkan driver at all.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <bit>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/gpu_tracer.h"
#include "gpu/spirv.h"
#include "gpu/texel_buffers.h"
#include "common/text.h"
#include "gpu/vulkan_context.h"
#include "gpu_test_support.h"

extern char** environ;

namespace subcull {
namespace {

using test::GpuTest;

class GpuContext : public GpuTest {};

TEST_F(GpuContext, ListsDevicesAndChoosesASuitableOne) {
  const std::vector<gpu::DeviceInfo> devices = gpu::list_devices();
  ASSERT_FALSE(devices.empty());
  bool any_suitable = false;
  for (const gpu::DeviceInfo& d : devices) {
    EXPECT_FALSE(d.name.empty());
    any_suitable |= d.suitable;
  }
  EXPECT_TRUE(any_suitable);
  const gpu::DeviceInfo& chosen = ctx().device_info();
  EXPECT_TRUE(chosen.suitable);
  EXPECT_TRUE(ctx().validation_enabled());
  // A discrete GPU wins when there is one.
  bool has_discrete = false;
  for (const gpu::DeviceInfo& d : devices) has_discrete |= d.suitable && d.type == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  if (has_discrete) {
    EXPECT_EQ(chosen.type, VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU);
  }
  std::printf("device: %s; subgroup %u, max allocation %s MiB, storage range %s MiB, float64 %d, int64 atomics %d\n",
              ctx().describe().c_str(), ctx().features().subgroup_size,
              mib_string(ctx().features().max_allocation_bytes).c_str(),
              mib_string(ctx().features().max_storage_range).c_str(), ctx().features().float64,
              ctx().features().int64_atomics);
}

TEST_F(GpuContext, ExplicitDeviceIndex) {
  gpu::ContextOptions o;
  o.validation = true;
  o.device_index = static_cast<int>(ctx().device_info().index);
  gpu::VulkanContext second(o);
  EXPECT_EQ(second.device_info().name, ctx().device_info().name);
  EXPECT_EQ(second.validation_errors(), 0u);

  o.device_index = 1000;
  try {
    gpu::VulkanContext bad(o);
    ADD_FAILURE() << "device index 1000 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
}

TEST_F(GpuContext, ValidationErrorsAreCounted) {
  // A deliberate misuse: a buffer of size 0 is invalid usage the layer reports.
  VkBufferCreateInfo bci{};
  bci.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  bci.size = 0;
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer = VK_NULL_HANDLE;
  const VkResult r = vkCreateBuffer(ctx().device(), &bci, nullptr, &buffer);
  if (r == VK_SUCCESS && buffer) vkDestroyBuffer(ctx().device(), buffer, nullptr);
  EXPECT_GE(ctx().validation_errors(), 1u);
  EXPECT_FALSE(ctx().validation_messages().empty());
  ctx().clear_messages();  // expected: not a failure of this test
}

TEST_F(GpuContext, BufferBeyondDeviceLimitIsInputError) {
  const VkDeviceSize too_big = ctx().features().max_buffer_bytes + 1;
  try {
    gpu::Buffer b(ctx(), "triangles", too_big, gpu::Memory::device);
    ADD_FAILURE() << "buffer of " << too_big << " bytes accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("scene too large for the device"), std::string::npos) << m;
    EXPECT_NE(m.find("'triangles'"), std::string::npos) << m;
    EXPECT_NE(m.find("MiB >"), std::string::npos) << m;
  }
}

// A CPU driver's device memory is host memory: a buffer beyond what the host has left
// is refused before it is allocated (the budget stands in for a small machine).
TEST_F(GpuContext, ACpuDevicesBufferBeyondTheHostMemoryIsInputError) {
  if (ctx().device_info().type != VK_PHYSICAL_DEVICE_TYPE_CPU) GTEST_SKIP() << "not a CPU device";
  ASSERT_EQ(setenv("SUBCULL_HOST_MEMORY", std::to_string(std::uint64_t(1) << 20).c_str(), 1), 0);  // below the RSS
  try {
    gpu::Buffer b(ctx(), "triangles", VkDeviceSize(64) << 20, gpu::Memory::device);
    ADD_FAILURE() << "buffer accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m, "too large for the host memory: buffer 'triangles' of " + ctx().device_info().name +
                     " needs about 64.0 MiB, 0.0 MiB are available");
  }
  unsetenv("SUBCULL_HOST_MEMORY");
  EXPECT_NO_THROW(gpu::Buffer(ctx(), "triangles", VkDeviceSize(64) << 20, gpu::Memory::device));
}

TEST_F(GpuContext, TexelViewBeyondDeviceLimitIsInputError) {
  const VkDeviceSize limit = ctx().features().max_texel_buffer_elements;
  ASSERT_GE(limit, 65536u);  // the Vulkan minimum
  EXPECT_NO_THROW(gpu::TexelBufferSet::check_texels(ctx(), "BVH children", limit * 16, VK_FORMAT_R32G32B32A32_UINT));
  try {
    gpu::TexelBufferSet::check_texels(ctx(), "BVH children", (limit + 1) * 16, VK_FORMAT_R32G32B32A32_UINT);
    ADD_FAILURE() << (limit + 1) << " texels accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("scene too large for the device"), std::string::npos) << m;
    EXPECT_NE(m.find("'BVH children'"), std::string::npos) << m;
    EXPECT_NE(m.find("maxTexelBufferElements"), std::string::npos) << m;
  }
}

TEST_F(GpuContext, BufferRoundTripMappedAndStaged) {
  std::vector<std::uint32_t> data(300000);
  std::iota(data.begin(), data.end(), 7u);
  for (bool map : {true, false}) {
    gpu::Buffer b(ctx(), map ? "mapped" : "staged", data.size() * 4, gpu::Memory::device, map);
    if (!map) {
      EXPECT_EQ(b.mapped(), nullptr);
    }
    EXPECT_NE(b.address(), 0u);
    b.upload(std::span<const std::uint32_t>(data));
    const std::uint32_t patch[3] = {1, 2, 3};
    b.upload(patch, sizeof patch, 4000);
    std::vector<std::uint32_t> back(data.size());
    b.download(std::span<std::uint32_t>(back));
    std::vector<std::uint32_t> expect = data;
    expect[1000] = 1, expect[1001] = 2, expect[1002] = 3;
    EXPECT_EQ(back, expect) << (map ? "mapped" : "staged");
  }
}

TEST_F(GpuContext, EmbeddedSpirv) {
  for (auto code : {gpu::spirv::trace_fast(), gpu::spirv::trace_portable()}) {
    ASSERT_GT(code.size(), 5u);
    EXPECT_EQ(code[0], 0x07230203u);
  }
}

TEST(GpuDispatch, GridCoversEveryGroup) {
  EXPECT_EQ(gpu::dispatch_grid(0, 65535).x, 0u);
  for (std::uint64_t groups : {1ull, 7ull, 65535ull, 65536ull, 200000ull, 65535ull * 65535ull}) {
    const gpu::DispatchGrid g = gpu::dispatch_grid(groups, 65535);
    EXPECT_LE(g.x, 65535u);
    EXPECT_GE(std::uint64_t(g.x) * g.y, groups);
    EXPECT_LT(std::uint64_t(g.x) * (g.y - 1), groups);  // no empty row
  }
  EXPECT_THROW(gpu::dispatch_grid(65535ull * 65535ull + 1, 65535), RuntimeError);
}

TEST(GpuDispatch, ToleranceThresholdMatchesDoubleComparison) {
  for (double t : {1.0 / 32.0, 0.1, 1e-7, 0.3333333333333333}) {
    const float f = gpu::tolerance_threshold(t);
    for (float e : {f, std::nextafter(f, 0.0f), std::nextafter(f, 1.0f), static_cast<float>(t)})
      EXPECT_EQ(double(e) < t, e < f) << t << " " << e;
  }
  // The segment_error() constant the kernel spells as bits (cull_lut.glsl).
  EXPECT_EQ(std::bit_cast<std::uint32_t>(5.96e-8f), 0x337FFAE5u);
  EXPECT_EQ(std::bit_cast<std::uint32_t>(kSlabFarScale), 0x3F800003u);
}

TEST_F(GpuContext, FenceTimeoutBecomesAnError) {
  test::TestScene& ts = test::default_scene();
  gpu::GpuTracer tracer(ctx(), ts.bvh);
  const std::vector<gpu::Ray> rays = test::camera_rays(ts.scene, 100000, 5);
  std::vector<gpu::Hit> hits(rays.size());
  TraceCounters counters;
  const double saved = ctx().fence_timeout_seconds();
  ctx().set_fence_timeout_seconds(0.0);
  try {
    tracer.trace(rays, hits, counters);
    ADD_FAILURE() << "100k rays finished within a zero timeout";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("did not finish"), std::string::npos) << e.what();
  }
  ctx().set_fence_timeout_seconds(saved);
  // The timed-out work finishes; the tracer stays usable.
  TraceCounters again;
  tracer.trace(rays, hits, again);
  EXPECT_EQ(again.rays, rays.size());
  EXPECT_FALSE(ctx().has_pending());
}

// No Vulkan driver: the test re-runs itself in a child process whose loader is
// pointed at a driver manifest that does not exist (the variable must be set before
// the process's first Vulkan call, so not in this process).
TEST(GpuNoDevice, ContextThrowsRuntimeError) {
  if (std::getenv("SUBCULL_GPU_NO_DEVICE_CHILD")) {
    try {
      gpu::ContextOptions o;
      o.validation = true;
      gpu::VulkanContext ctx(o);
      std::printf("CHILD: context created on %s\n", ctx.device_info().name.c_str());
      std::exit(3);
    } catch (const RuntimeError& e) {
      std::printf("CHILD: RuntimeError: %s\n", e.what());
      std::fflush(stdout);
      std::exit(std::string(e.what()).find("no Vulkan device/driver") != std::string::npos ? 0 : 4);
    } catch (const std::exception& e) {
      std::printf("CHILD: other exception: %s\n", e.what());
      std::exit(5);
    }
  }

  std::vector<std::string> env_strings;
  for (char** e = environ; *e; ++e) {
    const std::string s = *e;
    if (s.rfind("VK_ICD_FILENAMES=", 0) == 0 || s.rfind("VK_DRIVER_FILES=", 0) == 0 ||
        s.rfind("VK_ADD_DRIVER_FILES=", 0) == 0 || s.rfind("GTEST_", 0) == 0)
      continue;
    env_strings.push_back(s);
  }
  env_strings.push_back("VK_ICD_FILENAMES=/nonexistent/subcull_no_such_icd.json");
  env_strings.push_back("VK_DRIVER_FILES=/nonexistent/subcull_no_such_icd.json");
  env_strings.push_back("SUBCULL_GPU_NO_DEVICE_CHILD=1");
  std::vector<char*> envp;
  for (std::string& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);

  std::string exe = "/proc/self/exe", filter = "--gtest_filter=GpuNoDevice.ContextThrowsRuntimeError";
  char* argv[] = {exe.data(), filter.data(), nullptr};
  int out[2];
  ASSERT_EQ(pipe(out), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv, envp.data());
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  ASSERT_EQ(spawned, 0) << std::strerror(spawned);
  std::string output;
  char buf[4096];
  for (ssize_t n; (n = read(out[0], buf, sizeof buf)) > 0;) output.append(buf, static_cast<std::size_t>(n));
  close(out[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 0) << output;
  EXPECT_NE(output.find("CHILD: RuntimeError: no Vulkan device/driver"), std::string::npos) << output;
}

}  // namespace
}  // namespace subcull
