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

namespace {

constexpr std::uint32_t kMinStack = 16;
static_assert(kCodebookSize == SC_CODEBOOK_SIZE && kAllSetIndex == SC_CODE_ALL_SET);
static_assert(kMaskContexts - 1 <= SC_META_CONTEXT_MASK, "mask contexts must fit meta bits 8..15");

// Words of one packed mask row (ceil(R^3 / 32)).
std::uint32_t mask_words(std::uint32_t res) { return (res * res * res + 31u) / 32u; }

void pack_mask(const VoxelMask& mask, std::uint32_t words, std::vector<std::uint32_t>& out) {
  for (std::uint32_t k = 0; k < words; ++k)
    out.push_back(static_cast<std::uint32_t>(mask.words[k >> 1] >> (32u * (k & 1u))));
}

uvec2 address_words(VkDeviceAddress a) {
  return {static_cast<std::uint32_t>(a & 0xFFFFFFFFull), static_cast<std::uint32_t>(a >> 32)};
}

// The stack entries the kernel reserves: BvhStats::max_stack rounded up to a power of
// two (so scenes share compiled kernels), never below it.
std::uint32_t stack_entries(const WideBvh& bvh) {
  const std::uint32_t need = std::max(bvh.stats.max_stack, 1u);
  std::uint32_t size = std::max(std::bit_ceil(need), kMinStack);
  if (size > kMaxTraversalStack) size = std::max(kMaxTraversalStack, need);
  return size;
}

}  // namespace

float tolerance_threshold(double tolerance) {
  float f = static_cast<float>(tolerance);
  if (static_cast<double>(f) < tolerance) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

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
    : ctx_(ctx), options_(options), io_(std::make_unique<Io>()), timestamps_(ctx, 2) {
  const DeviceFeatures& f = ctx.features();
  const bool fast_ok = f.float64 && f.int64 && f.int64_atomics && f.fp32_nan_preserve;
  switch (options.variant) {
    case KernelVariant::automatic: fast_ = fast_ok; break;
    case KernelVariant::fast:
      if (!fast_ok)
        throw InputError("the fast GPU kernel needs shaderFloat64, shaderInt64, shaderBufferInt64Atomics and "
                         "shaderSignedZeroInfNanPreserveFloat32; " + ctx.device_info().name + " lacks one");
      fast_ = true;
      break;
    case KernelVariant::portable: fast_ = false; break;
  }
  if (bvh.children.empty() || bvh.triangles.empty()) throw InputError("GPU tracer: empty BVH");
  root_ = bvh.root;
  warm_origin_ = bvh.bounds.center();
  stack_size_ = stack_entries(bvh);

  // Culling data.
  std::vector<BvhChild> children = bvh.children;
  std::vector<std::uint32_t> codebook_words, lut_words;
  if (cull && cull->config.ray_mask != RayMaskMode::none) {
    const CullConfig& c = cull->config;
    if (c.ray_mask != RayMaskMode::lut)
      throw InputError("GPU culling supports the LUT ray mask only (not '" + c.name() + "')");
    if (!c.compressed) throw InputError("GPU culling needs compressed (codebook) masks, not raw ones ('" + c.name() + "')");
    if (c.res < 2 || c.res > kMaxGridRes) throw InputError("GPU culling: R must be 2.." + std::to_string(kMaxGridRes));
    const RayMaskLut& lut = cull->lut;
    const std::size_t fc = static_cast<std::size_t>(lut.face_cells());
    if (cull->codes.size() != bvh.children.size() || lut.res != c.res ||
        lut.face_face.size() != fc * fc || lut.inner_face.size() != static_cast<std::size_t>(lut.inner_cells()) * fc ||
        !std::all_of(cull->codebook.tables.begin(), cull->codebook.tables.end(),
                     [](const std::vector<VoxelMask>& t) { return t.size() == kCodebookSize; }))
      throw InputError("GPU culling: the cull data does not belong to this BVH or is incomplete");
    cull_mode_ = SC_CULL_LUT;
    res_ = static_cast<std::uint32_t>(c.res);
    face_res_ = static_cast<std::uint32_t>(lut.face_res);
    tolerance_ = tolerance_threshold(c.tolerance);
    const std::uint32_t words = mask_words(res_);
    // The codebook index and its table (the mask context) go into meta, so the
    // kernel does not recompute the context from the box.
    for (std::size_t i = 0; i < children.size(); ++i) {
      const auto context = static_cast<std::uint32_t>(mask_context(bvh.children[i]));
      children[i].meta = (children[i].meta & ~(SC_META_CODE_MASK | (SC_META_CONTEXT_MASK << SC_META_CONTEXT_SHIFT))) |
                         cull->codes[i] | (context << SC_META_CONTEXT_SHIFT);
    }
    codebook_words.reserve(cull->codebook.tables.size() * kCodebookSize * words);
    for (const std::vector<VoxelMask>& table : cull->codebook.tables)
      for (const VoxelMask& m : table) pack_mask(m, words, codebook_words);
    lut_words.reserve((lut.face_face.size() + lut.inner_face.size()) * words);
    for (const VoxelMask& m : lut.face_face) pack_mask(m, words, lut_words);
    for (const VoxelMask& m : lut.inner_face) pack_mask(m, words, lut_words);
  } else {
    for (BvhChild& child : children) child.meta = (child.meta & ~SC_META_CODE_MASK) | SC_CODE_ALL_SET;
  }

  children_ = make_buffer(ctx, "BVH children", std::span<const BvhChild>(children));
  triangles_ = make_buffer(ctx, "triangles", std::span<const Triangle>(bvh.triangles));
  codebook_ = make_buffer(ctx, "mask codebook", std::span<const std::uint32_t>(codebook_words));
  lut_ = make_buffer(ctx, "ray-mask LUT", std::span<const std::uint32_t>(lut_words));
  counters_ = Buffer(ctx, "counters", SC_COUNTER_WORDS * sizeof(std::uint64_t), Memory::device, false);
  counters_readback_ = Buffer(ctx, "counters (readback)", counters_.size(), Memory::readback);
}

GpuTracer::~GpuTracer() {
  if (ctx_.has_pending()) ctx_.wait_idle();
}

std::uint64_t GpuTracer::device_bytes() const {
  return children_.size() + triangles_.size() + codebook_.size() + lut_.size();
}

const ComputePipeline& GpuTracer::pipeline(bool any_hit) {
  std::unique_ptr<ComputePipeline>& p = pipelines_[any_hit ? 1 : 0];
  if (!p) {
    SpecConstants sc;
    sc.set(SC_SPEC_CULL_MODE, cull_mode_)
        .set(SC_SPEC_RES, res_)
        .set(SC_SPEC_FACE_RES, face_res_)
        .set(SC_SPEC_STACK_SIZE, stack_size_)
        .set(SC_SPEC_ANY_HIT, any_hit)
        .set(SC_SPEC_TOLERANCE, tolerance_)
        .set(SC_SPEC_SUBGROUP, options_.subgroup_reduce && ctx_.features().subgroup_arithmetic);
    const std::span<const std::uint32_t> code = fast_ ? spirv::trace_fast() : spirv::trace_portable();
    p = std::make_unique<ComputePipeline>(ctx_, any_hit ? "trace any hit" : "trace closest hit", code, sc,
                                          static_cast<std::uint32_t>(sizeof(TraceParams)));
  }
  return *p;
}

void GpuTracer::warm_up() {
  const Ray ray{warm_origin_, 0.0f, glm::vec3(0.0f, 0.0f, 1.0f), std::numeric_limits<float>::infinity()};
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
  params.children = address_words(children_.address());
  params.triangles = address_words(triangles_.address());
  params.rays = address_words(io.rays.address());
  params.hits = address_words(io.hits.address());
  params.counters = address_words(counters_.address());
  params.cost = address_words(io.cost.address());
  params.codebook = address_words(codebook_.address());
  params.lut = address_words(lut_.address());
  params.ray_count = n;
  params.ray_kind = ray_kind;
  params.root = root_;
  params.flags = cost.empty() ? 0u : SC_TRACE_WRITE_COST;

  const std::uint32_t max_x = options_.max_groups_x ? options_.max_groups_x : ctx_.features().max_group_count_x;
  const DispatchGrid grid = dispatch_grid((std::uint64_t(n) + SC_TRACE_GROUP_SIZE - 1) / SC_TRACE_GROUP_SIZE, max_x);

  auto barrier = [](VkCommandBuffer cmd, VkPipelineStageFlags src, VkAccessFlags src_access, VkPipelineStageFlags dst,
                    VkAccessFlags dst_access) {
    VkMemoryBarrier b{};
    b.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    b.srcAccessMask = src_access;
    b.dstAccessMask = dst_access;
    vkCmdPipelineBarrier(cmd, src, dst, 0, 1, &b, 0, nullptr, 0, nullptr);
  };

  ctx_.submit_and_wait(any_hit ? "trace any hit" : "trace closest hit", [&](VkCommandBuffer cmd) {
    timestamps_.reset(cmd);
    if (io.staged) {
      const VkBufferCopy region{0, 0, VkDeviceSize(n) * sizeof(Ray)};
      vkCmdCopyBuffer(cmd, io.rays_up.handle(), io.rays.handle(), 1, &region);
    }
    vkCmdFillBuffer(cmd, counters_.handle(), 0, VK_WHOLE_SIZE, 0u);
    barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    timestamps_.write(cmd, 0, VK_PIPELINE_STAGE_TRANSFER_BIT);
    pipe.dispatch(cmd, &params, grid.x, grid.y);
    timestamps_.write(cmd, 1, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
    barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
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
    barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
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
  if (words[SC_COUNTER_ERROR_WORD] != 0)
    throw RuntimeError("GPU traversal stack overflow in " + std::to_string(words[SC_COUNTER_ERROR_WORD]) +
                       " rays (stack of " + std::to_string(stack_size_) + " entries): the BVH breaks its max_stack bound");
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
