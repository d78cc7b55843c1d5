#include "render/cpu_render.h"

#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <thread>

#include "render/camera_rays.h"
#include "render/sampling.h"

namespace subcull {

glm::vec3 offset_ray_origin(const glm::vec3& p, const glm::vec3& n) {
  constexpr float origin = 1.0f / 32.0f, float_scale = 1.0f / 65536.0f, int_scale = 256.0f;
  glm::vec3 out;
  for (int a = 0; a < 3; ++a) {
    const int of = int(int_scale * n[a]);
    const std::int32_t bits = std::bit_cast<std::int32_t>(p[a]);
    const float p_i = std::bit_cast<float>(bits + (p[a] < 0.0f ? -of : of));
    out[a] = std::fabs(p[a]) < origin ? p[a] + float_scale * n[a] : p_i;
  }
  return out;
}

namespace {

// One path through pixel (x, y), sample s. Adds its radiance and its traversal cost.
glm::vec3 trace_path(const Scene& scene, const WideBvh& bvh, const CameraFrame& frame,
                     const RenderSettings& st, std::uint32_t x, std::uint32_t y, std::uint32_t s,
                     std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT>& counters, float& cost) {
  Rng rng(st.seed, y * st.width + x, s);
  gpu::Ray ray = frame.ray(float(x) + rng.next(), float(y) + rng.next(), st.width, st.height);
  glm::vec3 radiance(0.0f), throughput(1.0f);
  for (std::uint32_t depth = 0; depth <= st.max_depth; ++depth) {
    TraceCounters& c = counters[depth == 0 ? gpu::SC_RAY_KIND_PRIMARY : gpu::SC_RAY_KIND_SECONDARY];
    const std::uint64_t before = c.intersections();
    const gpu::Hit hit = closest_hit(bvh, ray, c);
    cost += float(c.intersections() - before);
    if (hit.prim == gpu::SC_NO_HIT) {
      radiance += throughput * scene.environment;
      break;
    }
    const glm::uvec3 tri = scene.triangles[hit.prim];
    const glm::vec3 p0 = scene.positions[tri.x], p1 = scene.positions[tri.y],
                    p2 = scene.positions[tri.z];
    const Material& m = scene.materials[scene.material_ids[hit.prim]];
    radiance += throughput * m.emission;
    if (depth == st.max_depth) break;
    glm::vec3 n = glm::normalize(glm::cross(p1 - p0, p2 - p0));
    if (glm::dot(n, ray.dir) > 0.0f) n = -n;
    // Barycentric position is more accurate than origin + t * dir.
    const glm::vec3 p = (1.0f - hit.u - hit.v) * p0 + hit.u * p1 + hit.v * p2;
    throughput *= m.base_color;
    if (depth >= 2) {  // Russian roulette
      const float q = std::min(0.95f, std::max(throughput.x, std::max(throughput.y, throughput.z)));
      if (rng.next() >= q) break;
      throughput /= q;
    }
    ray.origin = offset_ray_origin(p, n);
    ray.dir = sample_cosine_hemisphere(n, rng.next(), rng.next());
    ray.tmin = 0.0f;
    ray.tmax = std::numeric_limits<float>::infinity();
  }
  return radiance;
}

}  // namespace

RenderResult render_cpu(const Scene& scene, const WideBvh& bvh, const RenderSettings& st,
                        const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  RenderResult result;
  result.image = Image(st.width, st.height);
  result.cost.assign(std::size_t(st.width) * st.height, 0.0f);
  const Camera camera = st.camera ? *st.camera : scene_camera(scene, float(st.width) / float(st.height));
  const CameraFrame frame(camera, st.width, st.height);

  const std::uint32_t threads =
      st.threads ? st.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<std::uint32_t> next_row{0}, rows_done{0};
  std::vector<std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT>> per_thread(threads);
  auto worker = [&](std::uint32_t t) {
    for (std::uint32_t y; (y = next_row++) < st.height;) {
      for (std::uint32_t x = 0; x < st.width; ++x) {
        glm::vec3 sum(0.0f);
        float cost = 0.0f;
        for (std::uint32_t s = 0; s < st.spp; ++s)
          sum += trace_path(scene, bvh, frame, st, x, y, s, per_thread[t], cost);
        result.image.at(x, y) = glm::vec4(sum / float(st.spp), 1.0f);
        result.cost[std::size_t(y) * st.width + x] = cost / float(st.spp);
      }
      ++rows_done;
    }
  };
  std::vector<std::thread> pool;
  for (std::uint32_t t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  if (progress) {
    std::thread main_worker(worker, 0);
    while (rows_done < st.height) {
      progress(rows_done, st.height);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    main_worker.join();
    progress(st.height, st.height);
  } else {
    worker(0);
  }
  for (auto& th : pool) th.join();
  for (const auto& pt : per_thread)
    for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) result.counters[k] += pt[k];
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace subcull
