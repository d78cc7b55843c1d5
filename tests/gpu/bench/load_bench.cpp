// load_bench.cpp: how fast the device reads random 32-byte records through a buffer
// address (four 64-bit or eight 32-bit loads) and through uniform texel buffers (two
// RGBA32UI or four RG32UI texels): the measurement behind the traversal's texel
// fetches (host/gpu/texel_buffers.h). A benchmark: it prints, and checks only that
// the four ways read the same data.
//
//   subcull_load_bench [RECORDS] [ITERATIONS] [REPEATS]
//
// Defaults: 1 M records (32 MiB, beyond the CPU caches, like a scene's BVH), 256 reads
// per invocation, 65536 invocations, 5 repeats with the four ways interleaved; medians
// of the timestamped dispatch.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "common/error.h"
#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/device_bvh.h"
#include "gpu/spirv.h"
#include "gpu/texel_buffers.h"
#include "gpu/vulkan_context.h"

using namespace subcull;

namespace {

struct Push {
  gpu::uvec2 records, out_words;
  std::uint32_t record_count, iterations;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::uint32_t records = argc > 1 ? std::uint32_t(std::atoi(argv[1])) : 1u << 20;
    const std::uint32_t iterations = argc > 2 ? std::uint32_t(std::atoi(argv[2])) : 256u;
    const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 5;
    constexpr std::uint32_t kInvocations = 65536, kGroup = 64;
    if (records == 0 || iterations == 0) throw InputError("usage: subcull_load_bench [RECORDS] [ITERATIONS] [REPEATS]");

    gpu::VulkanContext ctx;
    std::vector<std::uint32_t> words(std::size_t(records) * 8);
    for (std::size_t i = 0; i < words.size(); ++i) words[i] = std::uint32_t(i * 2654435761u) ^ std::uint32_t(i >> 7);
    const gpu::Buffer data = gpu::make_buffer(ctx, "records", std::span<const std::uint32_t>(words), true,
                                              VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT);
    gpu::Buffer out(ctx, "sums", kInvocations * 4, gpu::Memory::readback);
    const gpu::TexelView views[] = {{0, &data, VK_FORMAT_R32G32B32A32_UINT}, {1, &data, VK_FORMAT_R32G32_UINT}};
    const gpu::TexelBufferSet set(ctx, views);
    const char* names[] = {"buffer address, 4 x 64-bit", "buffer address, 8 x 32-bit", "texel fetch, 2 x RGBA32UI",
                           "texel fetch, 4 x RG32UI"};
    std::vector<std::unique_ptr<gpu::ComputePipeline>> pipes;
    for (std::uint32_t mode = 0; mode < 4; ++mode) {
      gpu::SpecConstants sc;
      sc.set(0u, mode);
      pipes.push_back(std::make_unique<gpu::ComputePipeline>(ctx, names[mode], gpu::spirv::load_bench(), sc,
                                                             std::uint32_t(sizeof(Push)), &set));
    }
    gpu::TimestampPool timestamps(ctx, 2);
    const Push push{gpu::address_words(data.address()), gpu::address_words(out.address()), records, iterations};

    std::vector<std::vector<double>> seconds(4);
    std::vector<std::uint32_t> checks(4);
    for (int rep = -1; rep < repeats; ++rep)  // rep -1: warm-up (lavapipe compiles at the first dispatch)
      for (std::uint32_t mode = 0; mode < 4; ++mode) {
        ctx.submit_and_wait("load bench", [&](VkCommandBuffer cmd) {
          timestamps.reset(cmd);
          timestamps.write(cmd, 0, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT);
          pipes[mode]->dispatch(cmd, &push, kInvocations / kGroup);
          timestamps.write(cmd, 1, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
        });
        if (rep >= 0) seconds[mode].push_back(timestamps.seconds(0, 1));
        std::vector<std::uint32_t> sums(kInvocations);
        out.download(std::span<std::uint32_t>(sums));
        std::uint32_t x = 0;
        for (std::uint32_t s : sums) x = x * 31u + s;
        checks[mode] = x;
      }

    std::printf("device %s; %u records of 32 bytes (%s MiB), %u invocations x %u reads; medians of %d\n\n",
                ctx.describe().c_str(), records, mib_string(data.size()).c_str(), kInvocations, iterations,
                repeats);
    std::printf("| read of one record | ms | M records/s | relative to 4 x 64-bit |\n|---|---|---|---|\n");
    const double base = median(seconds[0]);
    for (std::uint32_t mode = 0; mode < 4; ++mode) {
      const double s = median(seconds[mode]);
      std::printf("| %s | %.1f | %.1f | %.2f |\n", names[mode], 1e3 * s,
                  double(kInvocations) * iterations / s / 1e6, s / base);
    }
    for (std::uint32_t mode = 1; mode < 4; ++mode)
      if (checks[mode] != checks[0]) {
        std::fprintf(stderr, "error: '%s' read other data than '%s'\n", names[mode], names[0]);
        return 1;
      }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
