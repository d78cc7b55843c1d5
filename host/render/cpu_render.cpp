#include "render/cpu_render.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "common/error.h"
#include "common/host_memory.h"
#include "common/parallel.h"
#include "path_shading.h"
#include "render/camera_rays.h"
#include "render/lights.h"

namespace subcull {

namespace {

namespace sh = gpu::shading;
constexpr float kInf = std::numeric_limits<float>::infinity();

struct PathContext {
  const Scene& scene;
  const WideBvh& bvh;
  const CullData* cull;  // nullptr: no culling
  const LightTable& lights;
  const std::vector<gpu::GpuMaterial>& materials;
  const CameraFrame& frame;
  const RenderSettings& st;

  gpu::Hit closest(const gpu::Ray& ray, TraceCounters& c) const {
    if (cull) return closest_hit_filtered(bvh, ray, c, RayCuller(bvh, *cull, ray));
    return closest_hit(bvh, ray, c);
  }
  bool occluded(const gpu::Ray& ray, TraceCounters& c) const {
    if (cull) return any_hit_filtered(bvh, ray, c, RayCuller(bvh, *cull, ray));
    return any_hit(bvh, ray, c);
  }
};

// One path through pixel (x, y), sample s: the stages of the wavefront renderer in
// the same order (extend, miss or shade, connect), so the radiance sums in the same
// order too. Adds its traversal cost.
glm::vec3 trace_path(const PathContext& pc, std::uint32_t x, std::uint32_t y, std::uint32_t s,
                     std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT>& counters, std::uint64_t& cost) {
  const RenderSettings& st = pc.st;
  const std::uint32_t key = sh::path_key(st.seed, y * st.width + x, s);
  const float px = float(x) + sh::path_random(key, 0u, sh::SC_DIM_PIXEL_X);
  const float py = float(y) + sh::path_random(key, 0u, sh::SC_DIM_PIXEL_Y);
  gpu::Ray ray{pc.frame.origin, 0.0f,
               sh::camera_ray_direction(pc.frame.forward, pc.frame.right, pc.frame.up, px, py, st.width, st.height),
               kInf};
  glm::vec4 throughput(1.0f, 1.0f, 1.0f, 0.0f);
  glm::vec3 radiance(0.0f);
  for (std::uint32_t bounce = 0; bounce <= st.max_depth; ++bounce) {
    TraceCounters& c = counters[bounce == 0 ? gpu::SC_RAY_KIND_PRIMARY : gpu::SC_RAY_KIND_SECONDARY];
    const std::uint64_t before = c.intersections();
    const gpu::Hit hit = pc.closest(ray, c);
    cost += c.intersections() - before;
    if (hit.prim == gpu::SC_NO_HIT) {
      radiance = radiance + glm::vec3(throughput) * pc.scene.environment;
      break;
    }
    const glm::uvec3 tri = pc.scene.triangles[hit.prim];
    const gpu::GpuMaterial& m = pc.materials[pc.scene.material_ids[hit.prim]];
    const std::uint32_t hit_light = pc.lights.triangle_light[hit.prim];
    const bool has_nee = !pc.lights.empty() && bounce < st.max_depth;
    gpu::EmissiveTriangle none{};
    const gpu::EmissiveTriangle& nee_light =
        has_nee ? pc.lights.lights[pc.lights.select(sh::path_random(key, bounce, sh::SC_DIM_LIGHT_SELECT))] : none;
    const sh::ShadeResult r = sh::shade_hit(
        m, pc.scene.positions[tri.x], pc.scene.positions[tri.y], pc.scene.positions[tri.z], hit, ray.dir, throughput,
        hit_light != gpu::SC_NO_LIGHT, hit_light != gpu::SC_NO_LIGHT ? pc.lights.lights[hit_light] : none, has_nee,
        nee_light, key, bounce, st.max_depth);
    radiance = radiance + r.emitted;
    if (r.shadow) {
      const gpu::Ray shadow{r.shadow_origin, 0.0f, r.shadow_dir, 1.0f};
      TraceCounters& sc = counters[gpu::SC_RAY_KIND_SHADOW];
      const std::uint64_t shadow_before = sc.intersections();
      const bool blocked = pc.occluded(shadow, sc);
      cost += sc.intersections() - shadow_before;
      if (!blocked) radiance = radiance + r.shadow_weight;
    }
    if (!r.extend) break;
    ray = {r.next_origin, 0.0f, r.next_dir, kInf};
    throughput = glm::vec4(r.next_throughput, r.next_pdf);
  }
  return radiance;
}

}  // namespace

RenderResult render_cpu(const Scene& scene, const WideBvh& bvh, const RenderSettings& st, const Progress& progress,
                        const CullData* cull) {
  if (st.width == 0 || st.height == 0 || st.spp == 0) throw InputError("render: empty image or no samples");
  if (st.first_sample > 0xFFFFFFFFu - st.spp) throw InputError("render: sample index above 2^32");
  // The image and the per-pixel cost.
  check_host_memory(scene.source,
                    "rendering a " + std::to_string(st.width) + "x" + std::to_string(st.height) + " image",
                    std::uint64_t(st.width) * st.height * (sizeof(glm::vec4) + sizeof(float)));
  const auto start = std::chrono::steady_clock::now();
  RenderResult result;
  result.device = "cpu";
  result.image = Image(st.width, st.height);
  result.cost.assign(std::size_t(st.width) * st.height, 0.0f);
  const Camera camera = st.camera ? *st.camera : scene_camera(scene, float(st.width) / float(st.height));
  const CameraFrame frame(camera, st.width, st.height);
  const LightTable lights = build_light_table(scene);
  const std::vector<gpu::GpuMaterial> materials = shading_materials(scene);
  const CullData* filter = cull && cull->config.ray_mask != RayMaskMode::none ? cull : nullptr;
  const PathContext pc{scene, bvh, filter, lights, materials, frame, st};

  const std::uint32_t threads = st.threads ? st.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<std::uint32_t> next_row{0}, rows_done{0};
  std::atomic<std::uint64_t> rays_done{0};
  std::vector<std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT>> per_thread(threads);
  FirstError error;
  std::atomic<std::uint32_t> running{0};  // workers started and not yet returned
  auto trace_rows = [&](std::uint32_t t) {
    for (std::uint32_t y; !error.failed() && (y = next_row++) < st.height;) {
      std::uint64_t rays_before = 0;
      for (const TraceCounters& c : per_thread[t]) rays_before += c.rays;
      for (std::uint32_t x = 0; x < st.width; ++x) {
        glm::vec3 sum(0.0f);
        std::uint64_t cost = 0;
        for (std::uint32_t s = 0; s < st.spp; ++s)
          sum += trace_path(pc, x, y, st.first_sample + s, per_thread[t], cost);
        result.image.at(x, y) = glm::vec4(sum / float(st.spp), 1.0f);
        result.cost[std::size_t(y) * st.width + x] = float(double(cost) / double(st.spp));
      }
      std::uint64_t rays_after = 0;
      for (const TraceCounters& c : per_thread[t]) rays_after += c.rays;
      rays_done += rays_after - rays_before;
      ++rows_done;
    }
  };
  auto worker = [&](std::uint32_t t) {
    error.run([&] { trace_rows(t); });
    --running;
  };
  auto report = [&] {
    const std::uint32_t rows = rows_done;
    RenderProgress p;
    p.fraction = double(rows) / double(st.height);
    p.samples_total = st.spp;
    p.samples_done = rows == st.height ? st.spp : 0;
    p.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    p.rays = rays_done;
    progress(p);
  };
  {
    // Every worker on its own thread, while this one reports progress until all have
    // returned (also when one failed). Without a thread to give, this one is the worker.
    ThreadGroup pool(threads);
    for (std::uint32_t t = 0; t < threads; ++t) {
      ++running;
      if (!pool.start([&worker, t] { worker(t); })) {
        --running;
        break;
      }
    }
    if (pool.size() == 0) {
      ++running;
      worker(0);
    }
    while (progress && running > 0) {
      report();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }  // joins the workers
  error.rethrow();
  if (progress) report();
  for (const auto& pt : per_thread)
    for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) result.counters[k] += pt[k];
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace subcull
