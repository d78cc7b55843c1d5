// device_bvh.cpp: BVH and mask uploads, kernel variant choice, traversal constants.
#include "gpu/device_bvh.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"

namespace subcull::gpu {

namespace {

constexpr std::uint32_t kMinStack = 16;
static_assert(kCodebookSize == SC_CODEBOOK_SIZE && kAllSetIndex == SC_CODE_ALL_SET);
static_assert(kMaskContexts - 1 <= SC_META_CONTEXT_MASK, "mask contexts must fit meta bits 8..15");
static_assert(2 * SC_LEAF_CONTEXT_FIRST == SC_MASK_CONTEXTS,
              "the kernel's triangle tables follow the children's, one per leaf context (mask_context())");

// 32-bit words per packed mask: R^3 bits in whole 64-bit words (mask_words() of
// voxel_mask.h; MASK_WORDS of traverse.glsl), so the kernels can read rows 64 bits at
// a time.
std::uint32_t packed_words(std::uint32_t res) { return 2u * static_cast<std::uint32_t>(mask_words(int(res))); }

void pack_mask(const VoxelMask& mask, std::uint32_t words, std::vector<std::uint32_t>& out) {
  for (std::uint32_t k = 0; k < words; ++k)
    out.push_back(static_cast<std::uint32_t>(mask.words[k >> 1] >> (32u * (k & 1u))));
}

// A MaskArray holds its masks in the packed layout already, 64 bits at a time.
void pack_masks(const MaskArray& masks, std::vector<std::uint32_t>& out) {
  for (const std::uint64_t w : masks.words()) {
    out.push_back(static_cast<std::uint32_t>(w));
    out.push_back(static_cast<std::uint32_t>(w >> 32));
  }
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

bool use_fast_kernels(const VulkanContext& ctx, KernelVariant variant) {
  const DeviceFeatures& f = ctx.features();
  const bool fast_ok = f.float64 && f.int64 && f.int64_atomics && f.fp32_nan_preserve;
  switch (variant) {
    case KernelVariant::automatic: return fast_ok;
    case KernelVariant::fast:
      if (!fast_ok)
        throw InputError("the fast GPU kernel needs shaderFloat64, shaderInt64, shaderBufferInt64Atomics and "
                         "shaderSignedZeroInfNanPreserveFloat32; " + ctx.device_info().name + " lacks one");
      return true;
    case KernelVariant::portable: return false;
  }
  return false;
}

DeviceBvh::DeviceBvh(VulkanContext& ctx, const WideBvh& bvh, const CullData* cull) {
  if (bvh.children.empty() || bvh.triangles.empty()) throw InputError("GPU tracer: empty BVH");
  root_ = bvh.root;
  center_ = bvh.bounds.center();
  stack_size_ = stack_entries(bvh);
  width_ = bvh.width;

  // Culling data.
  std::vector<BvhChild> children = bvh.children;
  std::vector<Triangle> coded_triangles;  // with triangle masks: each triangle's code in meta
  std::vector<std::uint32_t> codebook_words, lut_words;
  if (cull && cull->config.ray_mask != RayMaskMode::none) {
    const CullConfig& c = cull->config;
    if (c.ray_mask != RayMaskMode::lut)
      throw InputError("GPU culling supports the LUT ray mask only (not '" + c.name() + "')");
    if (c.res < 2 || c.res > kMaxGridRes) throw InputError("GPU culling: R must be 2.." + std::to_string(kMaxGridRes));
    const RayMaskLut& lut = cull->lut;
    const std::size_t fc = static_cast<std::size_t>(lut.face_cells());
    const bool complete = c.compressed ? cull->codes.size() == bvh.children.size() &&
                                             std::all_of(cull->codebook.tables.begin(), cull->codebook.tables.end(),
                                                         [](const std::vector<VoxelMask>& t) { return t.size() == kCodebookSize; })
                                       : cull->masks.size() == bvh.children.size();
    if (!complete || lut.res != c.res || lut.face_face.size() != fc * fc ||
        lut.inner_face.size() != static_cast<std::size_t>(lut.inner_cells()) * fc)
      throw InputError("GPU culling: the cull data does not belong to this BVH or is incomplete");
    cull_mode_ = c.compressed ? SC_CULL_LUT : SC_CULL_LUT_RAW;
    res_ = static_cast<std::uint32_t>(c.res);
    face_res_ = static_cast<std::uint32_t>(lut.face_res);
    tolerance_ = tolerance_threshold(c.tolerance);
    const std::uint32_t words = packed_words(res_);
    // The codebook index and its table (the mask context) go into meta, so the
    // kernel does not recompute the context from the box. Raw masks: the "codebook"
    // holds each record's own mask, and the code only marks the all-set ones (the
    // kernel skips their lookup, as the C++ traversal does).
    for (std::size_t i = 0; i < children.size(); ++i) {
      const auto context = c.compressed ? static_cast<std::uint32_t>(mask_context(bvh.children[i])) : 0u;
      const std::uint32_t code = c.compressed ? cull->codes[i] : cull->child_all_set(std::uint32_t(i)) ? SC_CODE_ALL_SET : 0u;
      children[i].meta = (children[i].meta & ~(SC_META_CODE_MASK | (SC_META_CONTEXT_MASK << SC_META_CONTEXT_SHIFT))) |
                         code | (context << SC_META_CONTEXT_SHIFT);
    }
    if (c.compressed) {
      codebook_words.reserve(cull->codebook.tables.size() * kCodebookSize * words);
      for (const std::vector<VoxelMask>& table : cull->codebook.tables)
        for (const VoxelMask& m : table) pack_mask(m, words, codebook_words);
    } else {
      codebook_words.reserve(cull->masks.size() * words);
      pack_masks(cull->masks, codebook_words);
    }
    if (c.triangle_masks) {
      // The extension on the device (triangle_pattern() in cull_lut.glsl): codes in the
      // triangle records and the leaf contexts' tables after the children's, or with
      // raw masks each triangle's own mask after the children's and its index in the
      // record.
      const bool triangles_complete =
          c.compressed ? cull->triangle_codes.size() == bvh.triangles.size() &&
                             std::all_of(cull->triangle_codebook.tables.begin() + kFirstLeafContext,
                                         cull->triangle_codebook.tables.end(),
                                         [](const std::vector<VoxelMask>& t) { return t.size() == kCodebookSize; })
                       : cull->triangle_masks.size() == bvh.triangles.size();
      if (!triangles_complete)
        throw InputError("GPU culling: the triangle masks do not belong to this BVH or are incomplete");
      coded_triangles = bvh.triangles;
      for (std::size_t t = 0; t < coded_triangles.size(); ++t)
        coded_triangles[t].meta = c.compressed ? cull->triangle_codes[t] : std::uint32_t(children.size() + t);
      if (c.compressed) {
        for (int context = kFirstLeafContext; context < kMaskContexts; ++context)
          for (const VoxelMask& m : cull->triangle_codebook.tables[std::size_t(context)]) pack_mask(m, words, codebook_words);
      } else {
        pack_masks(cull->triangle_masks, codebook_words);
      }
      triangle_masks_ = true;
    }
    lut_words.reserve((lut.face_face.size() + lut.inner_face.size()) * words);
    for (const VoxelMask& m : lut.face_face) pack_mask(m, words, lut_words);
    for (const VoxelMask& m : lut.inner_face) pack_mask(m, words, lut_words);
  } else {
    for (BvhChild& child : children) child.meta = (child.meta & ~SC_META_CODE_MASK) | SC_CODE_ALL_SET;
  }

  // Children and triangles are read as 128-bit texels (2 and 3 per record), masks and
  // LUT rows as 64-bit ones (a row is whole 64-bit words).
  constexpr VkBufferUsageFlags kTexel = VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
  constexpr VkFormat kRecordTexel = VK_FORMAT_R32G32B32A32_UINT, kMaskTexel = VK_FORMAT_R32G32_UINT;
  const std::string codebook_name = cull_mode_ == SC_CULL_LUT_RAW ? "object masks" : "mask codebook";
  // The views' limit, checked before anything is uploaded (TexelBufferSet checks again).
  TexelBufferSet::check_texels(ctx, "BVH children", children.size() * sizeof(BvhChild), kRecordTexel);
  TexelBufferSet::check_texels(ctx, "triangles", bvh.triangles.size() * sizeof(Triangle), kRecordTexel);
  TexelBufferSet::check_texels(ctx, codebook_name, codebook_words.size() * 4, kMaskTexel);
  TexelBufferSet::check_texels(ctx, "ray-mask LUT", lut_words.size() * 4, kMaskTexel);
  children_ = make_buffer(ctx, "BVH children", std::span<const BvhChild>(children), true, kTexel);
  triangles_ = make_buffer(ctx, "triangles",
                           std::span<const Triangle>(triangle_masks_ ? coded_triangles : bvh.triangles), true, kTexel);
  codebook_ = make_buffer(ctx, codebook_name, std::span<const std::uint32_t>(codebook_words), true, kTexel);
  lut_ = make_buffer(ctx, "ray-mask LUT", std::span<const std::uint32_t>(lut_words), true, kTexel);
  const TexelView views[] = {
      {SC_BINDING_CHILDREN, &children_, kRecordTexel},
      {SC_BINDING_TRIANGLES, &triangles_, kRecordTexel},
      {SC_BINDING_CODEBOOK, &codebook_, kMaskTexel},
      {SC_BINDING_LUT, &lut_, kMaskTexel},
  };
  set_ = TexelBufferSet(ctx, views);
}

std::uint64_t DeviceBvh::bytes() const {
  return children_.size() + triangles_.size() + codebook_.size() + lut_.size();
}

SpecConstants DeviceBvh::constants(bool any_hit, bool subgroup_reduce) const {
  SpecConstants sc;
  sc.set(SC_SPEC_CULL_MODE, cull_mode_)
      .set(SC_SPEC_RES, res_)
      .set(SC_SPEC_FACE_RES, face_res_)
      .set(SC_SPEC_STACK_SIZE, stack_size_)
      .set(SC_SPEC_ANY_HIT, any_hit)
      .set(SC_SPEC_TOLERANCE, tolerance_)
      .set(SC_SPEC_SUBGROUP, subgroup_reduce)
      .set(SC_SPEC_WIDTH, width_)
      .set(SC_SPEC_TRIANGLE_MASKS, triangle_masks_);
  return sc;
}

void DeviceBvh::check_traversal_errors(const std::uint64_t (&words)[SC_COUNTER_WORDS]) const {
  if (words[SC_COUNTER_ERROR_WORD] != 0)
    throw RuntimeError("GPU traversal stack overflow in " + std::to_string(words[SC_COUNTER_ERROR_WORD]) +
                       " rays (stack of " + std::to_string(stack_size_) + " entries): the BVH breaks its max_stack bound");
  if (words[SC_COUNTER_LOOP_LIMIT_WORD] != 0)
    throw RuntimeError("the device ended the GPU traversal loop before its rays were done (in " +
                       std::to_string(words[SC_COUNTER_LOOP_LIMIT_WORD]) +
                       " invocations; lavapipe stops a shader's loops after 65535 iterations): a ray needs "
                       "more steps than this driver allows");
}

}  // namespace subcull::gpu
