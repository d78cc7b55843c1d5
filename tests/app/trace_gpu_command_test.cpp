// `subcull trace --gpu`: the same hit file as the CPU, with and without culling, and a
// clear error when there is no Vulkan driver.
#include <random>

#include <gtest/gtest.h>

#include "app_runner.h"
#include "io/ray_files.h"

namespace subcull::test {
namespace {

std::vector<gpu::Ray> rays_at_the_fur_ball(std::uint32_t count) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<gpu::Ray> rays;
  for (std::uint32_t i = 0; i < count; ++i) {
    const glm::vec3 o(3.0f * u(rng), 1.5f + 1.5f * u(rng), 4.5f + u(rng));
    const glm::vec3 target(1.5f * u(rng), 0.5f + u(rng), 1.5f * u(rng));
    rays.push_back({o, 0.0f, target - o, std::numeric_limits<float>::infinity()});
  }
  return rays;
}

TEST(TraceGpuCommand, WritesTheCpuHitFileByteForByte) {
  const auto dir = temp_dir("trace_gpu");
  write_rays(dir / "rays.bin", rays_at_the_fur_ball(4000));
  const std::string rays = (dir / "rays.bin").string();
  const AppRun cpu = run_app({"trace", "default", "--rays", rays, "--hits", (dir / "cpu.bin").string()}, dir);
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  const std::string expected = read_text_file(dir / "cpu.bin");
  ASSERT_EQ(expected.size(), 4000u * sizeof(gpu::Hit));
  for (const char* cull : {"none", "lut"}) {
    const auto out = dir / (std::string("gpu_") + cull + ".bin");
    const AppRun g = run_app({"trace", "default", "--rays", rays, "--hits", out.string(), "--gpu",
                              "--validation", "--cull", cull}, dir);
    ASSERT_EQ(g.exit_code, 0) << g.err;
    EXPECT_EQ(g.err.find("vulkan error"), std::string::npos) << g.err;
    EXPECT_EQ(g.err.find("vulkan warning"), std::string::npos) << g.err;
    EXPECT_TRUE(read_text_file(out) == expected) << "GPU hits differ from the CPU's, --cull " << cull;
  }
}

TEST(TraceGpuCommand, NoVulkanDriverIsOneClearLineAndExitOne) {
  const auto dir = temp_dir("trace_gpu_nodriver");
  write_rays(dir / "rays.bin", rays_at_the_fur_ball(10));
  const std::string command = std::string("VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json ") +
                              shell_quote(SUBCULL_APP_PATH) + " trace default --gpu --rays " +
                              shell_quote((dir / "rays.bin").string()) + " --hits " +
                              shell_quote((dir / "h.bin").string()) + " 2>" + shell_quote((dir / "err.txt").string());
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = read_text_file(dir / "err.txt");
  EXPECT_NE(err.find("no Vulkan device"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

}  // namespace
}  // namespace subcull::test
