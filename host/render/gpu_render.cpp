// gpu_render.cpp: buffers, pipelines and the per-batch command buffers of the
// wavefront renderer (see gpu_render.h).
#include "render/gpu_render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/host_memory.h"
#include "common/text.h"
#include "gpu/buffer.h"
#include "gpu/compute_pipeline.h"
#include "gpu/spirv.h"
#include "render/camera_rays.h"
#include "render/lights.h"
#include "wavefront_layout.h"

namespace subcull {

namespace {

using gpu::memory_barrier;

using gpu::Buffer;
using gpu::ComputePipeline;
using gpu::Memory;

constexpr std::uint32_t kMaxPaths = 1u << 22;  // 16384 groups: well inside one grid row

enum Stage : std::uint32_t {
  kGenerate,
  kExtendPrimary,
  kExtendSecondary,
  kMiss,
  kShade,
  kConnect,
  kAccumulate,
  kStageCount
};
constexpr const char* kStageNames[kStageCount] = {"generate", "extend_primary", "extend_secondary", "miss",
                                                  "shade",    "connect",        "accumulate"};

// Timestamps of one batch: the start, then one after each dispatch.
constexpr std::uint32_t kMaxTimestamps = 3 + 4 * (gpu::SC_WF_MAX_DEPTH + 1);

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Between two stages: everything a dispatch wrote is visible to the next dispatch,
// including its indirect arguments.
void stage_barrier(VkCommandBuffer cmd) {
  memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                 VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT);
}

}  // namespace

struct GpuRenderer::Impl {
  gpu::VulkanContext& ctx;
  GpuRenderOptions options;
  bool map = true;  // map device memory where the device allows it
  bool fast = true;
  gpu::DeviceBvh bvh;
  Buffer prim_shading, materials, lights;
  std::uint32_t light_count = 0;
  glm::vec3 environment{0.0f};
  std::optional<Camera> camera;
  Aabb bounds;
  std::unique_ptr<ComputePipeline> generate, extend, connect, miss, shade, accumulate;
  bool warmed = false;

  // Sized by render(), reused while big enough.
  std::uint32_t capacity = 0;
  Buffer rays, hits, throughput, radiance, path_cost, shadow_rays, shadow_weight;
  Buffer ray_queue, miss_queue, hit_queue, shadow_queue;
  std::uint64_t pixels = 0;
  Buffer image, pixel_cost;
  Buffer control, counters, table;
  gpu::TimestampPool timestamps;

  Impl(gpu::VulkanContext& c, const Scene& scene, const WideBvh& wide, const CullData* cull,
       const GpuRenderOptions& o)
      : ctx(c), options(o), map(!o.force_staging), fast(gpu::use_fast_kernels(c, o.variant)), bvh(c, wide, cull),
        timestamps(c, kMaxTimestamps) {
    const LightTable table_data = build_light_table(scene);
    // Per scene triangle: where the BVH keeps it, and its light. Shading reads the
    // vertices and material there (WavefrontScene::prim_shading).
    std::vector<gpu::uvec2> shading(scene.triangle_count(), gpu::uvec2(0u, gpu::SC_NO_LIGHT));
    for (std::size_t i = 0; i < wide.triangles.size(); ++i) {
      const std::uint32_t prim = wide.triangles[i].prim;
      shading[prim] = gpu::uvec2(static_cast<std::uint32_t>(i), table_data.triangle_light[prim]);
    }
    const std::vector<gpu::GpuMaterial> mats = shading_materials(scene);
    prim_shading = gpu::make_buffer(c, "shading per triangle", std::span<const gpu::uvec2>(shading), map);
    materials = gpu::make_buffer(c, "materials", std::span<const gpu::GpuMaterial>(mats), map);
    lights = gpu::make_buffer(c, "lights", std::span<const gpu::EmissiveTriangle>(table_data.lights), map);
    light_count = static_cast<std::uint32_t>(table_data.lights.size());
    environment = scene.environment;
    camera = scene.camera;
    bounds = scene.bounds();
    counters = Buffer(c, "render counters", gpu::SC_COUNTER_WORDS * sizeof(std::uint64_t), Memory::device, map);
    table = Buffer(c, "wavefront table", sizeof(gpu::WavefrontScene), Memory::device, map);

    const std::uint32_t push = sizeof(gpu::WavefrontPush);
    const bool subgroup = o.subgroup_reduce && c.features().subgroup_arithmetic;
    const std::span<const std::uint32_t> trace_code = fast ? gpu::spirv::wf_trace_fast() : gpu::spirv::wf_trace_portable();
    generate = std::make_unique<ComputePipeline>(c, "wavefront generate", gpu::spirv::wf_generate(), gpu::SpecConstants{}, push);
    extend = std::make_unique<ComputePipeline>(c, "wavefront extend", trace_code, bvh.constants(false, subgroup), push,
                                               &bvh.traversal_set());
    connect = std::make_unique<ComputePipeline>(c, "wavefront connect", trace_code, bvh.constants(true, subgroup), push,
                                                &bvh.traversal_set());
    miss = std::make_unique<ComputePipeline>(c, "wavefront miss", gpu::spirv::wf_miss(), gpu::SpecConstants{}, push);
    shade = std::make_unique<ComputePipeline>(c, "wavefront shade", gpu::spirv::wf_shade(), gpu::SpecConstants{}, push);
    accumulate = std::make_unique<ComputePipeline>(c, "wavefront accumulate", gpu::spirv::wf_accumulate(),
                                                   gpu::SpecConstants{}, push);
  }

  std::uint64_t scene_bytes() const {
    return bvh.bytes() + prim_shading.size() + materials.size() + lights.size();
  }

  std::uint64_t device_bytes() const {
    std::uint64_t b = scene_bytes() + control.size() + counters.size() + table.size() + image.size() + pixel_cost.size();
    for (const Buffer* p : {&rays, &hits, &throughput, &radiance, &path_cost, &shadow_rays, &shadow_weight, &ray_queue,
                            &miss_queue, &hit_queue, &shadow_queue})
      b += p->size();
    return b;
  }

  void reserve(std::uint32_t paths, std::uint64_t pixel_count) {
    if (paths > capacity) {
      capacity = paths;
      const VkDeviceSize n = paths;
      rays = Buffer(ctx, "path rays", n * sizeof(gpu::Ray), Memory::device, map);
      hits = Buffer(ctx, "path hits", n * sizeof(gpu::Hit), Memory::device, map);
      throughput = Buffer(ctx, "path throughput", n * sizeof(glm::vec4), Memory::device, map);
      radiance = Buffer(ctx, "path radiance", n * sizeof(glm::vec4), Memory::device, map);
      path_cost = Buffer(ctx, "path cost", n * sizeof(std::uint32_t), Memory::device, map);
      shadow_rays = Buffer(ctx, "shadow rays", n * sizeof(gpu::Ray), Memory::device, map);
      shadow_weight = Buffer(ctx, "shadow weights", n * sizeof(glm::vec4), Memory::device, map);
      ray_queue = Buffer(ctx, "ray queue", n * sizeof(std::uint32_t), Memory::device, map);
      miss_queue = Buffer(ctx, "miss queue", n * sizeof(std::uint32_t), Memory::device, map);
      hit_queue = Buffer(ctx, "hit queue", n * sizeof(std::uint32_t), Memory::device, map);
      shadow_queue = Buffer(ctx, "shadow queue", n * sizeof(std::uint32_t), Memory::device, map);
    }
    if (pixel_count != pixels) {
      pixels = pixel_count;
      image = Buffer(ctx, "image", pixel_count * sizeof(glm::vec4), Memory::device, map);
      pixel_cost = Buffer(ctx, "pixel cost", pixel_count * sizeof(std::uint32_t), Memory::device, map);
    }
    if (!control.valid())
      control = Buffer(ctx, "queue control", VkDeviceSize(gpu::SC_WF_QUEUES) * (gpu::SC_WF_MAX_DEPTH + 1) *
                                                 sizeof(gpu::QueueRecord),
                       Memory::device, map, VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT);
  }

  void write_table(const CameraFrame& frame, const RenderSettings& st) {
    gpu::WavefrontScene s{};
    s.counters = gpu::address_words(counters.address());
    s.triangles = gpu::address_words(bvh.triangles_address());
    s.prim_shading = gpu::address_words(prim_shading.address());
    s.materials = gpu::address_words(materials.address());
    s.lights = gpu::address_words(lights.address());
    s.control = gpu::address_words(control.address());
    s.ray_queue = gpu::address_words(ray_queue.address());
    s.miss_queue = gpu::address_words(miss_queue.address());
    s.hit_queue = gpu::address_words(hit_queue.address());
    s.shadow_queue = gpu::address_words(shadow_queue.address());
    s.rays = gpu::address_words(rays.address());
    s.hits = gpu::address_words(hits.address());
    s.throughput = gpu::address_words(throughput.address());
    s.radiance = gpu::address_words(radiance.address());
    s.path_cost = gpu::address_words(path_cost.address());
    s.shadow_rays = gpu::address_words(shadow_rays.address());
    s.shadow_weight = gpu::address_words(shadow_weight.address());
    s.image = gpu::address_words(image.address());
    s.pixel_cost = gpu::address_words(pixel_cost.address());
    s.camera_origin = glm::vec4(frame.origin, 0.0f);
    s.camera_forward = glm::vec4(frame.forward, 0.0f);
    s.camera_right = glm::vec4(frame.right, 0.0f);
    s.camera_up = glm::vec4(frame.up, 0.0f);
    s.environment = environment;
    s.light_count = light_count;
    s.width = st.width;
    s.height = st.height;
    s.root = bvh.root();
    s.flags = 0;
    table.upload(&s, sizeof s);
  }

  gpu::WavefrontPush push(const RenderSettings& st) const {
    gpu::WavefrontPush p{};
    p.scene = gpu::address_words(table.address());
    p.seed = st.seed;
    p.max_depth = st.max_depth;
    return p;
  }

  // Zeroes the image, costs and counters; on the first render also runs every
  // pipeline once on empty queues (lavapipe compiles at the first dispatch).
  void clear_and_warm_up(const RenderSettings& st) {
    const gpu::WavefrontPush p = push(st);  // path_count 0, all queue counts 0
    ctx.submit_and_wait("wavefront setup", [&](VkCommandBuffer cmd) {
      memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                     VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
      vkCmdFillBuffer(cmd, image.handle(), 0, VK_WHOLE_SIZE, 0u);
      vkCmdFillBuffer(cmd, pixel_cost.handle(), 0, VK_WHOLE_SIZE, 0u);
      vkCmdFillBuffer(cmd, counters.handle(), 0, VK_WHOLE_SIZE, 0u);
      vkCmdFillBuffer(cmd, control.handle(), 0, VK_WHOLE_SIZE, 0u);
      memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                     VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                     VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT);
      if (!warmed)
        for (const ComputePipeline* pipe : {generate.get(), extend.get(), miss.get(), shade.get(), connect.get(),
                                            accumulate.get()}) {
          pipe->dispatch(cmd, &p, 1);
          stage_barrier(cmd);
        }
      memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                     VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_READ_BIT);
    });
    warmed = true;
  }

  // One batch: paths [0, n) are pixels first .. first + n - 1 at sample `sample`.
  // Returns the stage of each timestamp interval.
  std::vector<Stage> run_batch(const RenderSettings& st, std::uint32_t first, std::uint32_t n, std::uint32_t sample) {
    const std::uint32_t depth = st.max_depth;
    const std::uint32_t records = gpu::SC_WF_QUEUES * (depth + 1);
    std::vector<gpu::QueueRecord> init(records, gpu::QueueRecord{0u, 1u, 1u, 0u});
    init[gpu::SC_WF_QUEUE_RAY] = {(n + gpu::SC_WF_GROUP_SIZE - 1) / gpu::SC_WF_GROUP_SIZE, 1u, 1u, n};
    gpu::WavefrontPush p = push(st);
    p.path_count = n;
    p.first_pixel = first;
    p.sample_index = sample;
    std::vector<Stage> stages;
    ctx.submit_and_wait("wavefront batch", [&](VkCommandBuffer cmd) {
      std::uint32_t query = 0;
      auto stamp = [&](Stage s) {
        timestamps.write(cmd, query++, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
        stages.push_back(s);
      };
      memory_barrier(cmd,
                     VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT |
                         VK_PIPELINE_STAGE_TRANSFER_BIT,
                     VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                     VK_ACCESS_TRANSFER_WRITE_BIT);
      timestamps.reset(cmd);
      vkCmdUpdateBuffer(cmd, control.handle(), 0, init.size() * sizeof(gpu::QueueRecord), init.data());
      memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                     VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT,
                     VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT);
      timestamps.write(cmd, query++, VK_PIPELINE_STAGE_TRANSFER_BIT);

      const std::uint32_t groups = (n + gpu::SC_WF_GROUP_SIZE - 1) / gpu::SC_WF_GROUP_SIZE;
      generate->dispatch(cmd, &p, groups);
      stage_barrier(cmd);
      stamp(kGenerate);
      auto args = [&](std::uint32_t bounce, std::uint32_t queue) {
        return VkDeviceSize(bounce * gpu::SC_WF_QUEUES + queue) * sizeof(gpu::QueueRecord);
      };
      for (std::uint32_t bounce = 0; bounce <= depth; ++bounce) {
        p.bounce = bounce;
        extend->dispatch_indirect(cmd, &p, control.handle(), args(bounce, gpu::SC_WF_QUEUE_RAY));
        stage_barrier(cmd);
        stamp(bounce == 0 ? kExtendPrimary : kExtendSecondary);
        miss->dispatch_indirect(cmd, &p, control.handle(), args(bounce, gpu::SC_WF_QUEUE_MISS));
        stage_barrier(cmd);
        stamp(kMiss);
        shade->dispatch_indirect(cmd, &p, control.handle(), args(bounce, gpu::SC_WF_QUEUE_HIT));
        stage_barrier(cmd);
        stamp(kShade);
        connect->dispatch_indirect(cmd, &p, control.handle(), args(bounce, gpu::SC_WF_QUEUE_SHADOW));
        stage_barrier(cmd);
        stamp(kConnect);
      }
      p.bounce = 0;
      accumulate->dispatch(cmd, &p, groups);
      stage_barrier(cmd);
      stamp(kAccumulate);
      memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                     VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT);
    });
    return stages;
  }

  std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT> read_counters() const {
    std::uint64_t words[gpu::SC_COUNTER_WORDS];
    counters.download(std::span<std::uint64_t>(words));
    bvh.check_traversal_errors(words);
    std::array<TraceCounters, gpu::SC_RAY_KIND_COUNT> out{};
    for (std::uint32_t k = 0; k < gpu::SC_RAY_KIND_COUNT; ++k) {
      const std::uint64_t* c = words + k * gpu::SC_COUNTER_COUNT;
      TraceCounters& t = out[k];
      t.rays = c[gpu::SC_COUNTER_RAYS];
      t.nodes_visited = c[gpu::SC_COUNTER_NODES_VISITED];
      t.box_tests = c[gpu::SC_COUNTER_BOX_TESTS];
      t.box_hits = c[gpu::SC_COUNTER_BOX_HITS];
      t.children_culled = c[gpu::SC_COUNTER_CHILDREN_CULLED];
      t.tri_tests = c[gpu::SC_COUNTER_TRI_TESTS];
      t.tri_hits = c[gpu::SC_COUNTER_TRI_HITS];
    }
    return out;
  }

  RenderResult render(const RenderSettings& st, const Progress& progress) {
    if (st.width == 0 || st.height == 0 || st.spp == 0) throw InputError("render: empty image or no samples");
    if (st.first_sample > 0xFFFFFFFFu - st.spp) throw InputError("render: sample index above 2^32");
    if (st.max_depth > gpu::SC_WF_MAX_DEPTH)
      throw InputError("render: --max-depth " + std::to_string(st.max_depth) + " above " +
                       std::to_string(gpu::SC_WF_MAX_DEPTH));
    const double setup_start = now_seconds();
    RenderResult result;
    result.device = ctx.device_info().name;
    const std::uint64_t pixel_count = std::uint64_t(st.width) * st.height;
    if (pixel_count > 0xFFFFFFFFull) throw InputError("render: more than 2^32 pixels");
    // The path state is bounded; the image is not: say so in terms of the size.
    const VkDeviceSize image_bytes = pixel_count * sizeof(glm::vec4), limit = Buffer::max_bytes(ctx);
    if (limit && image_bytes > limit) {
      throw InputError("image too large for the device: " + std::to_string(st.width) + "x" +
                       std::to_string(st.height) + " needs " + mib_string(image_bytes) + " MiB > " +
                       mib_string(limit) + " MiB per buffer on " + ctx.device_info().name +
                       "; render a smaller --size");
    }
    // The image comes back to the host as sums and costs, then the result's image and cost.
    check_host_memory("", "rendering a " + std::to_string(st.width) + "x" + std::to_string(st.height) + " image",
                      pixel_count * 2 * (sizeof(glm::vec4) + sizeof(float)));
    const auto paths = static_cast<std::uint32_t>(
        std::min<std::uint64_t>(pixel_count, std::clamp<std::uint32_t>(st.max_paths, 1u, kMaxPaths)));
    reserve(paths, pixel_count);
    const Camera cam =
        st.camera ? *st.camera : (camera ? *camera : fit_camera(bounds, float(st.width) / float(st.height)));
    write_table(CameraFrame(cam, st.width, st.height), st);
    clear_and_warm_up(st);
    result.setup_seconds = now_seconds() - setup_start;

    const double start = now_seconds();
    const std::uint32_t batches_per_sample = static_cast<std::uint32_t>((pixel_count + paths - 1) / paths);
    const std::uint64_t total_batches = std::uint64_t(batches_per_sample) * st.spp;
    std::array<StageTime, kStageCount> stage_time{};
    for (std::uint32_t s = 0; s < kStageCount; ++s) stage_time[s].name = kStageNames[s];
    result.queue_lengths.assign(st.max_depth + 1, {0, 0, 0, 0});
    std::vector<gpu::QueueRecord> records(gpu::SC_WF_QUEUES * (st.max_depth + 1));
    std::uint64_t done = 0;
    for (std::uint32_t sample = 0; sample < st.spp; ++sample) {
      for (std::uint32_t b = 0; b < batches_per_sample; ++b) {
        const auto first = static_cast<std::uint32_t>(std::uint64_t(b) * paths);
        const auto n = static_cast<std::uint32_t>(std::min<std::uint64_t>(paths, pixel_count - first));
        const std::vector<Stage> stages = run_batch(st, first, n, st.first_sample + sample);
        const std::vector<double> dt = timestamps.intervals(static_cast<std::uint32_t>(stages.size() + 1));
        for (std::size_t i = 0; i < stages.size(); ++i) {
          stage_time[stages[i]].seconds += dt[i];
          ++stage_time[stages[i]].dispatches;
        }
        control.download(std::span<gpu::QueueRecord>(records));
        for (std::uint32_t k = 0; k <= st.max_depth; ++k)
          for (std::uint32_t q = 0; q < gpu::SC_WF_QUEUES; ++q)
            result.queue_lengths[k][q] += records[k * gpu::SC_WF_QUEUES + q].count;
        ++done;
        if (progress) {
          RenderProgress pr;
          pr.fraction = double(done) / double(total_batches);
          pr.samples_done = static_cast<std::uint32_t>(done / batches_per_sample);
          pr.samples_total = st.spp;
          pr.seconds = now_seconds() - start;
          for (const TraceCounters& c : read_counters()) pr.rays += c.rays;
          progress(pr);
        }
      }
    }
    result.counters = read_counters();
    std::vector<glm::vec4> sums(pixel_count);
    std::vector<std::uint32_t> costs(pixel_count);
    image.download(std::span<glm::vec4>(sums));
    pixel_cost.download(std::span<std::uint32_t>(costs));
    result.seconds = now_seconds() - start;

    result.image = Image(st.width, st.height);
    result.cost.resize(pixel_count);
    for (std::size_t i = 0; i < pixel_count; ++i) {
      result.image.pixels[i] = glm::vec4(glm::vec3(sums[i]) / float(st.spp), 1.0f);
      result.cost[i] = float(double(costs[i]) / double(st.spp));
    }
    result.stages.assign(stage_time.begin(), stage_time.end());
    result.trace_seconds[gpu::SC_RAY_KIND_PRIMARY] = stage_time[kExtendPrimary].seconds;
    result.trace_seconds[gpu::SC_RAY_KIND_SECONDARY] = stage_time[kExtendSecondary].seconds;
    result.trace_seconds[gpu::SC_RAY_KIND_SHADOW] = stage_time[kConnect].seconds;
    result.device_bytes = device_bytes();
    result.paths_in_flight = paths;
    result.batches = static_cast<std::uint32_t>(total_batches);
    return result;
  }
};

GpuRenderer::GpuRenderer(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh, const CullData* cull,
                         const GpuRenderOptions& options)
    : impl_(std::make_unique<Impl>(ctx, scene, bvh, cull, options)) {}

GpuRenderer::~GpuRenderer() {
  if (impl_ && impl_->ctx.has_pending()) impl_->ctx.wait_idle();
}

RenderResult GpuRenderer::render(const RenderSettings& settings, const Progress& progress) {
  return impl_->render(settings, progress);
}

std::uint32_t GpuRenderer::cull_mode() const { return impl_->bvh.cull_mode(); }
bool GpuRenderer::fast_variant() const { return impl_->fast; }
std::uint64_t GpuRenderer::scene_bytes() const { return impl_->scene_bytes(); }

RenderResult render_gpu(gpu::VulkanContext& ctx, const Scene& scene, const WideBvh& bvh, const RenderSettings& settings,
                        const Progress& progress, const CullData* cull, const GpuRenderOptions& options) {
  GpuRenderer renderer(ctx, scene, bvh, cull, options);
  return renderer.render(settings, progress);
}

}  // namespace subcull
