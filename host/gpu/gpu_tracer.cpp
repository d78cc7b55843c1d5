// gpu_tracer.cpp: uploads, kernel specialization, chunked dispatch, counter readback.
#include "gpu/gpu_tracer.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "common/error.h"
#include "gpu/spirv.h"

namespace subcull::gpu {

// Ray, hit and cost buffers of one chunk, with staging copies where the device
// memory is not mapped.
struct GpuTracer::Io {
  std::uint32_t capacity = 0;
  bool staged = false;
  Buffer rays, hits, cost;                  // device
  Buffer rays_up, hits_down, cost_down;     // staging (when staged)

  void reserve(VulkanContext& ctx, std::uint32_t n, bool force_staging) {
    if (n <= capacity) return;
    capacity = n;
    const bool map = !force_staging;
    rays = Buffer(ctx, "rays", VkDeviceSize(n) * sizeof(Ray), Memory::device, map);
    hits = Buffer(ctx, "hits", VkDeviceSize(n) * sizeof(Hit), Memory::device, map);
    cost = Buffer(ctx, "cost", VkDeviceSize(n) * sizeof(std::uint32_t), Memory::device, map);
    staged = !rays.mapped() || !hits.mapped() || !cost.mapped();
    if (staged) {
      rays_up = Buffer(ctx, "rays (staging)", rays.size(), Memory::host);
      hits_down = Buffer(ctx, "hits (readback)", hits.size(), Memory::readback);
      cost_down = Buffer(ctx, "cost (readback)", cost.size(), Memory::readback);
    }
  }
};

GpuTracer::GpuTracer(VulkanContext& ctx, const WideBvh& bvh, const CullData* cull, const GpuTracerOptions& options)
    : ctx_(ctx),
      options_(options),
      fast_(use_fast_kernels(ctx, options.variant)),
      bvh_(ctx, bvh, cull),
      io_(std::make_unique<Io>()),
      timestamps_(ctx, 2) {
  counters_ = Buffer(ctx, "counters", SC_COUNTER_WORDS * sizeof(std::uint64_t), Memory::device, false);
  counters_readback_ = Buffer(ctx, "counters (readback)", counters_.size(), Memory::readback);
}

GpuTracer::~GpuTracer() {
  if (ctx_.has_pending()) ctx_.wait_idle();
}

const ComputePipeline& GpuTracer::pipeline(bool any_hit) {
  std::unique_ptr<ComputePipeline>& p = pipelines_[any_hit ? 1 : 0];
  if (!p) {
    const SpecConstants sc =
        bvh_.constants(any_hit, options_.subgroup_reduce && ctx_.features().subgroup_arithmetic);
    const std::span<const std::uint32_t> code = fast_ ? spirv::trace_fast() : spirv::trace_portable();
    p = std::make_unique<ComputePipeline>(ctx_, any_hit ? "trace any hit" : "trace closest hit", code, sc,
                                          static_cast<std::uint32_t>(sizeof(TraceParams)), &bvh_.traversal_set());
  }
  return *p;
}

void GpuTracer::warm_up() {
  const Ray ray{bvh_.center(), 0.0f, glm::vec3(0.0f, 0.0f, 1.0f), std::numeric_limits<float>::infinity()};
  Hit hit;
  TraceCounters discard;
  for (bool any : {false, true}) trace({&ray, 1}, {&hit, 1}, discard, any);
}

void GpuTracer::trace(std::span<const Ray> rays, std::span<Hit> hits, TraceCounters& counters, bool any_hit,
                      std::uint32_t ray_kind, std::span<std::uint32_t> cost) {
  if (hits.size() != rays.size()) throw std::invalid_argument("GpuTracer::trace: rays and hits differ in size");
  if (!cost.empty() && cost.size() != rays.size())
    throw std::invalid_argument("GpuTracer::trace: rays and cost differ in size");
  if (ray_kind >= SC_RAY_KIND_COUNT) throw std::invalid_argument("GpuTracer::trace: bad ray kind");
  last_gpu_seconds_ = 0.0;
  const std::size_t chunk = std::max<std::uint32_t>(options_.chunk_rays, 1u);
  for (std::size_t begin = 0; begin < rays.size(); begin += chunk) {
    const std::size_t n = std::min(chunk, rays.size() - begin);
    trace_chunk(rays.subspan(begin, n), hits.subspan(begin, n),
                cost.empty() ? std::span<std::uint32_t>{} : cost.subspan(begin, n), any_hit, ray_kind, counters);
  }
}

void GpuTracer::trace_chunk(std::span<const Ray> rays, std::span<Hit> hits, std::span<std::uint32_t> cost,
                            bool any_hit, std::uint32_t ray_kind, TraceCounters& counters) {
  const auto n = static_cast<std::uint32_t>(rays.size());
  if (n == 0) return;
  const ComputePipeline& pipe = pipeline(any_hit);
  Io& io = *io_;
  io.reserve(ctx_, n, options_.force_staging);
  if (io.staged) io.rays_up.upload(rays);
  else io.rays.upload(rays);

  TraceParams params{};
  params.rays = address_words(io.rays.address());
  params.hits = address_words(io.hits.address());
  params.counters = address_words(counters_.address());
  params.cost = address_words(io.cost.address());
  params.ray_count = n;
  params.ray_kind = ray_kind;
  params.root = bvh_.root();
  params.flags = cost.empty() ? 0u : SC_TRACE_WRITE_COST;

  const std::uint32_t max_x = options_.max_groups_x ? options_.max_groups_x : ctx_.features().max_group_count_x;
  const DispatchGrid grid = dispatch_grid((std::uint64_t(n) + SC_TRACE_GROUP_SIZE - 1) / SC_TRACE_GROUP_SIZE, max_x);

  ctx_.submit_and_wait(any_hit ? "trace any hit" : "trace closest hit", [&](VkCommandBuffer cmd) {
    timestamps_.reset(cmd);
    if (io.staged) {
      const VkBufferCopy region{0, 0, VkDeviceSize(n) * sizeof(Ray)};
      vkCmdCopyBuffer(cmd, io.rays_up.handle(), io.rays.handle(), 1, &region);
    }
    vkCmdFillBuffer(cmd, counters_.handle(), 0, VK_WHOLE_SIZE, 0u);
    memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    timestamps_.write(cmd, 0, VK_PIPELINE_STAGE_TRANSFER_BIT);
    pipe.dispatch(cmd, &params, grid.x, grid.y);
    timestamps_.write(cmd, 1, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
    memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
            VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT);
    if (io.staged) {
      const VkBufferCopy hit_region{0, 0, VkDeviceSize(n) * sizeof(Hit)};
      vkCmdCopyBuffer(cmd, io.hits.handle(), io.hits_down.handle(), 1, &hit_region);
      if (!cost.empty()) {
        const VkBufferCopy cost_region{0, 0, VkDeviceSize(n) * sizeof(std::uint32_t)};
        vkCmdCopyBuffer(cmd, io.cost.handle(), io.cost_down.handle(), 1, &cost_region);
      }
    }
    const VkBufferCopy counter_region{0, 0, counters_.size()};
    vkCmdCopyBuffer(cmd, counters_.handle(), counters_readback_.handle(), 1, &counter_region);
    memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
            VK_ACCESS_HOST_READ_BIT);
  });
  last_gpu_seconds_ += timestamps_.seconds(0, 1);

  if (io.staged) {
    io.hits_down.download(hits);
    if (!cost.empty()) io.cost_down.download(cost);
  } else {
    io.hits.download(hits);
    if (!cost.empty()) io.cost.download(cost);
  }

  std::uint64_t words[SC_COUNTER_WORDS];
  counters_readback_.download(std::span<std::uint64_t>(words));
  bvh_.check_traversal_errors(words);
  const std::uint64_t* c = words + ray_kind * SC_COUNTER_COUNT;
  counters.rays += c[SC_COUNTER_RAYS];
  counters.nodes_visited += c[SC_COUNTER_NODES_VISITED];
  counters.box_tests += c[SC_COUNTER_BOX_TESTS];
  counters.box_hits += c[SC_COUNTER_BOX_HITS];
  counters.children_culled += c[SC_COUNTER_CHILDREN_CULLED];
  counters.tri_tests += c[SC_COUNTER_TRI_TESTS];
  counters.tri_hits += c[SC_COUNTER_TRI_HITS];
}

}  // namespace subcull::gpu
