// gpu_trace_bench.cpp: GPU vs CPU closest-hit throughput for the same rays, culling
// off and by LUT (R = 4, 6; optimized codebook and raw masks), with the counters (a benchmark: it prints, it does not
// assert; the tests check correctness).
//
//   subcull_gpu_bench [SCENE|default] [RAYS] [REPEATS] [gpu]
//
// With "gpu" the CPU columns are skipped (the CPU counters are still computed once, to
// check the GPU's). The configurations run interleaved within each repeat, so their
// ratios come from the same stretch of machine time.
// Rays: half camera-like (one eye outside the bounds to random points inside), half
// incoherent (tests/gpu/gpu_rays.h random_rays). CPU: the reference traversal on one
// thread and on all threads. GPU: after warm-up (lavapipe compiles at the first
// dispatch); "kernel" is the timestamped dispatch, "wall" includes the ray upload and
// hit readback. Medians over REPEATS runs.
//
// Last row: the same rays through a pure slab-test kernel (shaders/slab_bench.comp:
// each ray against 64 consecutive child records, the traversal's record fetch and slab
// test and nothing else), interleaved with the others. Its box tests per second are
// the device's peak for box testing; the baseline traversal's share of it is printed
// after the table (issue 4 asks for at least a quarter).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sys/resource.h>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/parallel.h"
#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/device_bvh.h"
#include "gpu/gpu_tracer.h"
#include "gpu/spirv.h"
#include "gpu/vulkan_context.h"
#include "trace/traversal.h"
#include "gpu_rays.h"

using namespace subcull;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// User + system CPU time of the whole process: lavapipe runs the kernels on CPU threads,
// so around a dispatch this is the kernel's CPU time, steadier than its wall time on a
// shared machine.
double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double cpu_seconds(const WideBvh& bvh, const CullData* cull, std::span<const gpu::Ray> rays, std::uint32_t threads,
                   TraceCounters& counters) {
  std::vector<gpu::Hit> hits(rays.size());
  std::vector<TraceCounters> partial(resolve_threads(threads));
  const double start = now();
  parallel_for(rays.size(), 256, threads, [&](std::size_t b, std::size_t e, std::uint32_t t) {
    for (std::size_t i = b; i < e; ++i) {
      if (cull) hits[i] = closest_hit_filtered(bvh, rays[i], partial[t], RayCuller(bvh, *cull, rays[i]));
      else hits[i] = closest_hit(bvh, rays[i], partial[t]);
    }
  });
  const double s = now() - start;
  counters = {};
  for (const TraceCounters& p : partial) counters += p;
  return s;
}

// The slab kernel: each ray tests kSlabBoxes consecutive child records from a first
// one picked by its index (wrapping at the end), as slab_bench.comp does.
constexpr std::uint32_t kSlabBoxes = 64;
std::uint32_t slab_first_record(std::uint32_t ray, std::uint32_t records) { return ray * 2654435761u % records; }

struct SlabPush {
  gpu::uvec2 rays, out_words;
  std::uint32_t ray_count, record_count, boxes, pad;
};

// The boxes the slab kernel must find hit: the C++ slab test on the same records.
std::uint64_t cpu_slab_hits(const WideBvh& bvh, std::span<const gpu::Ray> rays) {
  const auto records = static_cast<std::uint32_t>(bvh.children.size());
  std::uint64_t hits = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const SlabRay slab(rays[i]);
    std::uint32_t record = slab_first_record(std::uint32_t(i), records);
    for (std::uint32_t k = 0; k < kSlabBoxes; ++k) {
      float t0, t1;
      hits += intersect_box(slab, bvh.children[record], rays[i].tmin, rays[i].tmax, t0, t1);
      record = record + 1 == records ? 0 : record + 1;
    }
  }
  return hits;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string scene_arg = argc > 1 ? argv[1] : "default";
    const std::uint32_t count = argc > 2 ? static_cast<std::uint32_t>(std::atol(argv[2])) : 200000u;
    const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 3;

    test::TestScene& ts = scene_arg == "default" ? test::default_scene() : test::file_scene(scene_arg);
    std::vector<gpu::Ray> rays = test::camera_rays(ts.scene, count / 2, 1);
    const std::vector<gpu::Ray> incoherent = test::random_rays(ts.scene, count - count / 2, 2);
    rays.insert(rays.end(), incoherent.begin(), incoherent.end());

    gpu::VulkanContext ctx;
    std::printf("scene %s: %zu triangles, %zu child records; %u rays (half camera, half incoherent)\n",
                scene_arg.c_str(), ts.scene.triangles.size(), ts.bvh.children.size(), count);
    std::printf("device %s; CPU threads %u; medians of %d runs\n\n", ctx.describe().c_str(), resolve_threads(0),
                repeats);
    std::printf("| config | CPU 1T Mrays/s | CPU %uT Mrays/s | GPU kernel Mrays/s | GPU wall Mrays/s | intersections | "
                "rel. intersections | rel. kernel time | GPU M box tests/s | kernel CPU s | rel. kernel CPU |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
                resolve_threads(0));

    const bool gpu_only = argc > 4 && std::string(argv[4]) == "gpu";
    struct Config {
      const CullData* cull;
      std::string name;
      std::unique_ptr<gpu::GpuTracer> tracer;
      std::vector<double> cpu1, cpun, kernel, wall, kernel_cpu;
      TraceCounters cpu_counters, gpu_counters;
    };
    std::vector<Config> configs;
    // The baseline, then R 4 and 6 with the optimized codebook and with raw masks.
    for (const auto& [res, compressed] : {std::pair{0, true}, {4, true}, {4, false}, {6, true}, {6, false}}) {
      Config c;
      c.cull = res ? &ts.cull(res, compressed) : nullptr;
      c.name = c.cull ? c.cull->config.name() : "baseline (none)";
      c.tracer = std::make_unique<gpu::GpuTracer>(ctx, ts.bvh, c.cull);
      c.tracer->warm_up();
      if (gpu_only) cpu_seconds(ts.bvh, c.cull, rays, 0, c.cpu_counters);
      configs.push_back(std::move(c));
    }
    // The slab kernel, on the baseline's device BVH.
    const gpu::DeviceBvh slab_bvh(ctx, ts.bvh, nullptr);
    const gpu::ComputePipeline slab(ctx, "slab bench", gpu::spirv::slab_bench(), slab_bvh.constants(false, false),
                                    std::uint32_t(sizeof(SlabPush)), &slab_bvh.traversal_set());
    const gpu::Buffer slab_rays = gpu::make_buffer(ctx, "slab rays", std::span<const gpu::Ray>(rays));
    gpu::Buffer slab_out(ctx, "slab hits", rays.size() * 8, gpu::Memory::readback);
    const gpu::TimestampPool slab_time(ctx, 2);
    const SlabPush slab_push{gpu::address_words(slab_rays.address()), gpu::address_words(slab_out.address()),
                             std::uint32_t(rays.size()), std::uint32_t(ts.bvh.children.size()), kSlabBoxes, 0};
    std::vector<double> slab_kernel, slab_cpu;
    std::uint64_t slab_hits = 0;
    auto run_slab = [&]() {
      const double start_cpu = process_cpu_seconds();
      ctx.submit_and_wait("slab bench", [&](VkCommandBuffer cmd) {
        slab_time.reset(cmd);
        slab_time.write(cmd, 0, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT);
        slab.dispatch(cmd, &slab_push, std::uint32_t((rays.size() + 255) / 256));
        slab_time.write(cmd, 1, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
      });
      const double cpu = process_cpu_seconds() - start_cpu;
      std::vector<gpu::uvec2> out(rays.size());
      slab_out.download(std::span<gpu::uvec2>(out));
      slab_hits = 0;
      for (const gpu::uvec2& o : out) slab_hits += o.x;
      return std::pair{slab_time.seconds(0, 1), cpu};
    };
    run_slab();  // warm-up: lavapipe compiles at the first dispatch

    std::vector<gpu::Hit> hits(rays.size());
    for (int r = 0; r < repeats; ++r) {
      const auto [kernel_s, cpu_s] = run_slab();
      slab_kernel.push_back(kernel_s);
      slab_cpu.push_back(cpu_s);
      for (Config& c : configs) {
        if (!gpu_only) {
          c.cpu1.push_back(cpu_seconds(ts.bvh, c.cull, rays, 1, c.cpu_counters));
          c.cpun.push_back(cpu_seconds(ts.bvh, c.cull, rays, 0, c.cpu_counters));
        }
        c.gpu_counters = {};
        const double start = now(), start_cpu = process_cpu_seconds();
        c.tracer->trace(rays, hits, c.gpu_counters);
        c.wall.push_back(now() - start);
        c.kernel_cpu.push_back(process_cpu_seconds() - start_cpu);
        c.kernel.push_back(c.tracer->last_gpu_seconds());
      }
    }
    const std::uint64_t baseline_intersections = configs[0].gpu_counters.intersections();
    const double baseline_kernel = median(configs[0].kernel);
    const double baseline_cpu = median(configs[0].kernel_cpu);
    const double m = double(rays.size()) * 1e-6;
    for (const Config& c : configs) {
      if (!(c.gpu_counters == c.cpu_counters)) std::printf("WARNING: GPU and CPU counters differ for %s\n", c.name.c_str());
      const double cpu1 = gpu_only ? 0.0 : m / median(c.cpu1), cpun = gpu_only ? 0.0 : m / median(c.cpun);
      std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %llu | %.3f | %.3f | %.1f | %.3f | %.3f |\n", c.name.c_str(), cpu1, cpun,
                  m / median(c.kernel), m / median(c.wall),
                  static_cast<unsigned long long>(c.gpu_counters.intersections()),
                  double(c.gpu_counters.intersections()) / double(baseline_intersections),
                  median(c.kernel) / baseline_kernel, double(c.gpu_counters.box_tests) * 1e-6 / median(c.kernel),
                  median(c.kernel_cpu), median(c.kernel_cpu) / baseline_cpu);
    }
    const double slab_tests = double(rays.size()) * kSlabBoxes;
    std::printf("| slab-test kernel (%u boxes per ray) | | | %.3f | | %.0f | | %.3f | %.1f | %.3f | %.3f |\n",
                kSlabBoxes, m / median(slab_kernel), slab_tests, median(slab_kernel) / baseline_kernel,
                slab_tests * 1e-6 / median(slab_kernel), median(slab_cpu), median(slab_cpu) / baseline_cpu);
    const double base_rate = double(configs[0].gpu_counters.box_tests) / median(configs[0].kernel);
    const double base_rate_cpu = double(configs[0].gpu_counters.box_tests) / baseline_cpu;
    std::printf("\nbaseline traversal's box tests per second over the slab-test kernel's: %.3f by kernel time, "
                "%.3f by kernel CPU time (issue 4's target: at least 0.25)\n",
                base_rate / (slab_tests / median(slab_kernel)), base_rate_cpu / (slab_tests / median(slab_cpu)));
    const std::uint64_t cpu_hits = cpu_slab_hits(ts.bvh, rays);
    if (slab_hits != cpu_hits)
      std::printf("WARNING: the slab kernel found %llu boxes hit, the C++ slab test %llu\n",
                  static_cast<unsigned long long>(slab_hits), static_cast<unsigned long long>(cpu_hits));
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
