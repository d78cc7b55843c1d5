// memory_limit_test.cpp: running out of host memory is one error line and exit code 1,
// at whatever point of the work it happens, and a scene that cannot fit the memory
// left is refused before the work with exit code 2. The commands run under address-space
// limits (ulimit -v) between the least that starts the program and the least that
// completes the command, so allocations fail in loading, the BVH build's thread team,
// the masks, the codebook and the multithreaded tracing in turn. Before the threads
// were made exception-safe (common/parallel.h), many of these limits ended the
// process with std::terminate (exit 134) or a segfault.
#include <cstdint>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app_runner.h"
#include "test_support.h"

namespace subcull {
namespace {

using test::AppRun;

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;  // the sanitizers reserve terabytes of address space
#else
constexpr bool kSanitized = false;
#endif

AppRun run_limited(const std::vector<std::string>& args, const std::filesystem::path& dir, std::uint64_t kib) {
  return test::run_app(args, dir, "ulimit -v " + std::to_string(kib) + " || exit 99; ");
}

// The least limit (KiB, to within `step`) in [lo, hi] at which ok(limit) holds,
// assuming it holds from some limit on; hi when it never does.
template <class Ok>
std::uint64_t least_limit(std::uint64_t lo, std::uint64_t hi, std::uint64_t step, Ok&& ok) {
  while (hi - lo > step) {
    const std::uint64_t mid = lo + (hi - lo) / 2;
    (ok(mid) ? hi : lo) = mid;
  }
  return hi;
}

void expect_clean_failures(const std::vector<std::string>& args, const std::string& name) {
  const auto dir = test::temp_dir("memory_limit_" + name);
  const std::uint64_t step = 1024;  // 1 MiB
  const std::uint64_t starts = least_limit(16 * 1024, 2 * 1024 * 1024, step, [&](std::uint64_t kib) {
    return run_limited({"--version"}, dir, kib).exit_code == 0;
  });
  const std::uint64_t completes = least_limit(
      starts, 8 * 1024 * 1024, step, [&](std::uint64_t kib) { return run_limited(args, dir, kib).exit_code == 0; });
  ASSERT_GT(completes, starts + 8 * step) << "too little room between starting and completing to test";

  int out_of_memory = 0;
  const int kLimits = 12;
  for (int i = 0; i < kLimits; ++i) {
    const std::uint64_t kib = starts + (completes - starts) * std::uint64_t(i) / kLimits;
    const AppRun run = run_limited(args, dir, kib);
    const std::vector<std::string> lines = run.err_lines();
    SCOPED_TRACE(name + " under ulimit -v " + std::to_string(kib) + ": " + run.err);
    if (run.exit_code == 0) continue;  // allocation is not strictly monotonic in the limit
    EXPECT_EQ(run.exit_code, 1);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].rfind("subcull: error: ", 0), 0u);
    // Named by its stage ("default: out of host memory while building the BVH"), or by
    // main() when it happened outside the stages that name it.
    out_of_memory += lines[0].find("default: out of host memory while ") != std::string::npos ||
                     lines[0] == "subcull: error: out of memory";
  }
  EXPECT_GT(out_of_memory, kLimits / 2) << name << ": starts at " << starts << " KiB, completes at " << completes;
}

TEST(MemoryLimit, TheCpuRenderFailsCleanlyAtEveryStage) {
  if (kSanitized) GTEST_SKIP() << "address-space limits do not apply under the sanitizers";
  const auto dir = test::temp_dir("memory_limit_render_out");
  expect_clean_failures({"render", "--cpu", "--threads", "2", "--size", "24x16", "--spp", "1", "-o",
                         (dir / "x.exr").string()},
                        "render");
}

TEST(MemoryLimit, StatsFailCleanlyAtEveryStage) {
  if (kSanitized) GTEST_SKIP() << "address-space limits do not apply under the sanitizers";
  expect_clean_failures({"stats", "--threads", "2", "--size", "16x16", "--res", "4"}, "stats");
}

// The checks before the work, with a budget that stands in for a small machine: the
// refusal names the scene, the stage and both sizes, and nothing is written.
// A Vulkan driver that cannot map its code under an address-space limit looks like no
// driver at all; the error then names the limit, so that it does not only send the
// user to install one.
TEST(MemoryLimit, ANoDriverErrorUnderALimitNamesTheLimit) {
  if (kSanitized) GTEST_SKIP() << "address-space limits do not apply under the sanitizers";
  const auto dir = test::temp_dir("memory_limit_devices");
  int named = 0;
  for (std::uint64_t mib : {64u, 100u, 150u}) {
    const AppRun run = run_limited({"devices"}, dir, mib * 1024);
    if (run.exit_code == 0) continue;  // the driver started within the limit
    if (run.exit_code >= 128) GTEST_SKIP() << "the driver crashed under the limit (README, Fuzzing)";
    const std::vector<std::string> lines = run.err_lines();
    ASSERT_EQ(lines.size(), 1u) << run.err;
    EXPECT_EQ(run.exit_code, 1) << lines[0];
    if (lines[0].find("no Vulkan device/driver") == std::string::npos) continue;
    EXPECT_NE(lines[0].find("the address space is limited to " + std::to_string(mib) + ".0 MiB (ulimit -v)"),
              std::string::npos)
        << lines[0];
    ++named;
  }
  if (named == 0) GTEST_SKIP() << "the driver started under every limit tried";
  // Without a limit the error (where there is no driver) says nothing of one.
  const AppRun free = test::run_app({"devices"}, dir);
  EXPECT_EQ(free.err.find("ulimit"), std::string::npos) << free.err;
}

TEST(MemoryLimit, AScenePastTheHostMemoryIsRefusedBeforeTheWork) {
  const auto dir = test::temp_dir("memory_budget");
  const auto out = dir / "x.exr";
  const AppRun run = test::run_app({"render", "--size", "16x16", "--spp", "1", "-o", out.string()}, dir,
                                   "SUBCULL_HOST_MEMORY=1048576 ");
  EXPECT_EQ(run.exit_code, 2);
  ASSERT_EQ(run.err_lines().size(), 1u) << run.err;
  EXPECT_TRUE(std::regex_match(run.err_lines()[0],
                               std::regex("subcull: error: default: too large for the host memory: building the BVH "
                                          "of [0-9]+ triangles needs about [0-9.]+ MiB, [0-9.]+ MiB are available")))
      << run.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  const AppRun bad = test::run_app({"info"}, dir, "SUBCULL_HOST_MEMORY=lots ");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(bad.err, "subcull: error: SUBCULL_HOST_MEMORY: 'lots' is not a number of bytes\n");
}

// Work that grows with the image or the ray count is checked too: the CPU and GPU
// renders' images and the stats rays, each refused with its size before any of it.
TEST(MemoryLimit, ImagesAndRaySetsPastTheHostMemoryAreRefused) {
  const auto dir = test::temp_dir("memory_budget_images");
  const std::string budget = "SUBCULL_HOST_MEMORY=800000000 ";  // 763 MiB for the whole process
  struct Case {
    std::vector<std::string> args;
    std::string what;
  };
  const std::vector<Case> cases = {
      {{"render", "--cpu", "--size", "16384x8192", "-o", (dir / "x.exr").string()}, "rendering a 16384x8192 image"},
      {{"render", "--size", "8192x8192", "-o", (dir / "x.exr").string()}, "rendering a 8192x8192 image"},
      {{"stats", "--size", "4096x4096"}, "tracing the stats rays of a 4096x4096 image"},
  };
  for (const Case& c : cases) {
    const AppRun run = test::run_app(c.args, dir, budget);
    SCOPED_TRACE(c.what + ": " + run.err);
    if (c.args[1] != "--cpu" && run.exit_code == 1 && run.err.find("Vulkan") != std::string::npos) continue;
    EXPECT_EQ(run.exit_code, 2);
    ASSERT_EQ(run.err_lines().size(), 1u);
    EXPECT_TRUE(std::regex_match(run.err_lines()[0],
                                 std::regex("subcull: error: default: too large for the host memory: " + c.what +
                                            " needs about [0-9.]+ MiB, [0-9.]+ MiB are available")));
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

}  // namespace
}  // namespace subcull
