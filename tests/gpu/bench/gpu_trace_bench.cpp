// gpu_trace_bench.cpp: GPU vs CPU closest-hit throughput for the same rays, culling
// off and by LUT (R = 4, 6), with the counters (a benchmark: it prints, it does not
// assert; the tests check correctness).
//
//   subcull_gpu_bench [SCENE|default] [RAYS] [REPEATS]
//
// Rays: half camera-like (one eye outside the bounds to random points inside), half
// incoherent (tests/gpu/gpu_rays.h random_rays). CPU: the reference traversal on one
// thread and on all threads. GPU: after warm-up (lavapipe compiles at the first
// dispatch); "kernel" is the timestamped dispatch, "wall" includes the ray upload and
// hit readback. Medians over REPEATS runs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/parallel.h"
#include "gpu/gpu_tracer.h"
#include "gpu/vulkan_context.h"
#include "gpu_rays.h"

using namespace subcull;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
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

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string scene_arg = argc > 1 ? argv[1] : "default";
    const std::uint32_t count = argc > 2 ? static_cast<std::uint32_t>(std::atol(argv[2])) : 200000u;
    const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 3;

    test::TestScene& ts = scene_arg == "default" ? test::default_scene() : test::file_scene(scene_arg);
    std::vector<gpu::Ray> rays = test::camera_rays(ts.scene, count / 2, 1);
    const std::vector<gpu::Ray> incoherent = test::random_rays(ts, count - count / 2, 2);
    rays.insert(rays.end(), incoherent.begin(), incoherent.end());

    gpu::VulkanContext ctx;
    std::printf("scene %s: %zu triangles, %zu child records; %u rays (half camera, half incoherent)\n",
                scene_arg.c_str(), ts.scene.triangles.size(), ts.bvh.children.size(), count);
    std::printf("device %s; CPU threads %u; medians of %d runs\n\n", ctx.describe().c_str(), resolve_threads(0),
                repeats);
    std::printf("| config | CPU 1T Mrays/s | CPU %uT Mrays/s | GPU kernel Mrays/s | GPU wall Mrays/s | intersections | "
                "rel. intersections |\n|---|---|---|---|---|---|---|\n",
                resolve_threads(0));

    std::uint64_t baseline_intersections = 0;
    for (int res : {0, 4, 6}) {
      const CullData* cull = res ? &ts.cull(res) : nullptr;
      const std::string name = cull ? cull->config.name() : "baseline (none)";
      gpu::GpuTracer tracer(ctx, ts.bvh, cull);
      tracer.warm_up();
      std::vector<double> cpu1, cpun, kernel, wall;
      TraceCounters cpu_counters, gpu_counters;
      std::vector<gpu::Hit> hits(rays.size());
      for (int r = 0; r < repeats; ++r) {
        cpu1.push_back(cpu_seconds(ts.bvh, cull, rays, 1, cpu_counters));
        cpun.push_back(cpu_seconds(ts.bvh, cull, rays, 0, cpu_counters));
        gpu_counters = {};
        const double start = now();
        tracer.trace(rays, hits, gpu_counters);
        wall.push_back(now() - start);
        kernel.push_back(tracer.last_gpu_seconds());
      }
      if (!(gpu_counters == cpu_counters)) std::printf("WARNING: GPU and CPU counters differ for %s\n", name.c_str());
      if (!cull) baseline_intersections = gpu_counters.intersections();
      const double m = double(rays.size()) * 1e-6;
      std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %llu | %.3f |\n", name.c_str(), m / median(cpu1),
                  m / median(cpun), m / median(kernel), m / median(wall),
                  static_cast<unsigned long long>(gpu_counters.intersections()),
                  double(gpu_counters.intersections()) / double(baseline_intersections));
    }
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
