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
  // Raw masks, the paper's hierarchical masks and the triangle-mask extension change
  // no hit either, on the GPU or the CPU.
  const std::vector<std::vector<std::string>> variants = {
      {"--codebook", "none"}, {"--masks", "approx1", "--codebook", "freq"}, {"--triangle-masks"},
      {"--triangle-masks", "--codebook", "none"}};
  for (const bool gpu : {true, false})
    for (std::size_t v = 0; v < variants.size(); ++v) {
      const auto out = dir / ((gpu ? "gpu_" : "cpu_") + std::to_string(v) + ".bin");
      std::vector<std::string> args = {"trace", "default", "--rays", rays, "--hits", out.string(), "--cull", "lut"};
      args.insert(args.end(), variants[v].begin(), variants[v].end());
      if (gpu) args.insert(args.end(), {"--gpu", "--validation"});
      const AppRun t = run_app(args, dir);
      ASSERT_EQ(t.exit_code, 0) << t.err;
      EXPECT_TRUE(read_text_file(out) == expected) << "a hit changed, gpu " << gpu << ", " << variants[v][0] << " "
                                                   << variants[v].back();
    }
}

// Subnormal components are zeros to the device: rays with some trace as on the CPU,
// and a direction of subnormals alone (a zero vector there, found by fuzzing to spin
// the GPU loop into lavapipe's limit) is bad input for both.
TEST(TraceGpuCommand, SubnormalDirectionsTraceAlikeOrAreRejected) {
  const auto dir = temp_dir("trace_gpu_subnormal");
  std::vector<gpu::Ray> rays = rays_at_the_fur_ball(800);
  const float sub = std::numeric_limits<float>::min() / 8;
  for (std::size_t i = 0; i < rays.size(); i += 5) rays[i].dir[static_cast<int>(i % 3)] = i % 2 ? sub : -sub;
  write_rays(dir / "rays.bin", rays);
  const std::string file = (dir / "rays.bin").string();
  const AppRun cpu = run_app({"trace", "default", "--rays", file, "--hits", (dir / "cpu.bin").string()}, dir);
  ASSERT_EQ(cpu.exit_code, 0) << cpu.err;
  const AppRun gpu = run_app({"trace", "default", "--rays", file, "--hits", (dir / "gpu.bin").string(), "--gpu",
                              "--validation", "--cull", "lut"}, dir);
  ASSERT_EQ(gpu.exit_code, 0) << gpu.err;
  EXPECT_TRUE(read_text_file(dir / "gpu.bin") == read_text_file(dir / "cpu.bin"));

  write_rays(dir / "zero.bin", std::vector<gpu::Ray>{{glm::vec3(-0.5f, 1.0f, 4.0f), 0.0f,
                                                      glm::vec3(2 * sub, -0.0f, -0.0f),
                                                      std::numeric_limits<float>::infinity()}});
  for (const bool on_gpu : {false, true}) {
    std::vector<std::string> args = {"trace", "default", "--rays", (dir / "zero.bin").string(), "--hits",
                                     (dir / "zero_hits.bin").string()};
    if (on_gpu) args.push_back("--gpu");
    const AppRun r = run_app(args, dir);
    EXPECT_EQ(r.exit_code, 2) << "gpu " << on_gpu << ": " << r.err;
    EXPECT_NE(r.err.find("zero.bin: ray 0 is invalid"), std::string::npos) << r.err;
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
