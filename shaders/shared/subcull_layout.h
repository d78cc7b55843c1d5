// subcull_layout.h: the data layout shared by the C++ host and the GLSL kernels.
//
// Both sides include this one file, so the node, triangle, ray, hit and counter
// layouts cannot drift apart. Every struct is a multiple of 16 bytes and uses only
// 4-byte scalars and vec3+scalar pairs, so std430 (GLSL) and C++ agree byte for byte.
#ifndef SUBCULL_LAYOUT_H
#define SUBCULL_LAYOUT_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace subcull::gpu {
using uint = std::uint32_t;
using vec3 = glm::vec3;
#define SC_CONST inline constexpr
#else
#define SC_CONST const
#endif

// ---- Wide BVH -----------------------------------------------------------------
// A node is a run of 2..8 consecutive child records. A reference names a node or a
// leaf in one 32-bit word:
//   inner: bit 31 = 0, bits 28..30 = child count - 1, bits 0..27 = first child record
//   leaf:  bit 31 = 1, bits 27..30 = triangle count - 1, bits 0..26 = first triangle
// Records are stored depth first, so every subtree's triangles are one contiguous
// range of the (leaf-ordered) triangle array.
SC_CONST uint SC_REF_LEAF_BIT = 0x80000000u;
SC_CONST uint SC_INNER_FIRST_MASK = 0x0FFFFFFFu;
SC_CONST uint SC_INNER_COUNT_SHIFT = 28u;
SC_CONST uint SC_LEAF_FIRST_MASK = 0x07FFFFFFu;
SC_CONST uint SC_LEAF_COUNT_SHIFT = 27u;
SC_CONST uint SC_MAX_WIDTH = 8u;
SC_CONST uint SC_MAX_LEAF_SIZE = 16u;

// One child box of a node. meta: bits 0..7 = codebook index of the child's object
// mask (255 = all ones), bits 8..31 reserved for culling flags.
struct BvhChild {
  vec3 lo;
  uint ref;
  vec3 hi;
  uint meta;
};

// Mask grids (mask_grid_box() in object_masks.h and cull_lut.glsl): an axis of a child
// box thinner than 2 * SC_MASK_GRID_PAD of its longest is grown by SC_MASK_GRID_PAD of
// the longest on both sides. A power of 2, so the scaling is exact on both sides. Of
// 2^-4 .. 2^-14 measured on the shared scenes, 2^-8 culled most: a thicker grid blurs
// where the ray crosses the plane, a thinner one fails the float error guard more often.
SC_CONST float SC_MASK_GRID_PAD = 0.00390625;  // 2^-8

// A triangle in leaf order. prim is the index of the triangle in the loaded scene.
// meta: 0, or on the device with the triangle-mask extension (SC_SPEC_TRIANGLE_MASKS):
// with a codebook (SC_CULL_LUT) bits 0..7 = the codebook index of the triangle's mask;
// with raw masks (SC_CULL_LUT_RAW) the index of its own mask in the masks buffer, where
// the triangles' masks follow the child records'.
struct Triangle {
  vec3 v0;
  uint prim;
  vec3 v1;
  uint material;
  vec3 v2;
  uint meta;
};

// The binary ray and hit records of `subcull trace` (and of the GPU ray buffers).
struct Ray {
  vec3 origin;
  float tmin;
  vec3 dir;
  float tmax;
};

SC_CONST uint SC_NO_HIT = 0xFFFFFFFFu;

struct Hit {
  float t;    // +infinity on a miss
  uint prim;  // triangle index in the scene's load order, SC_NO_HIT on a miss
  float u;
  float v;
};

// ---- Counters -------------------------------------------------------------------
// Per ray kind, SC_COUNTER_COUNT 64-bit counters in this order.
SC_CONST uint SC_COUNTER_RAYS = 0u;
SC_CONST uint SC_COUNTER_NODES_VISITED = 1u;
SC_CONST uint SC_COUNTER_BOX_TESTS = 2u;
SC_CONST uint SC_COUNTER_BOX_HITS = 3u;
SC_CONST uint SC_COUNTER_CHILDREN_CULLED = 4u;
SC_CONST uint SC_COUNTER_TRI_TESTS = 5u;
SC_CONST uint SC_COUNTER_TRI_HITS = 6u;
SC_CONST uint SC_COUNTER_COUNT = 7u;

SC_CONST uint SC_RAY_KIND_PRIMARY = 0u;
SC_CONST uint SC_RAY_KIND_SECONDARY = 1u;
SC_CONST uint SC_RAY_KIND_SHADOW = 2u;
SC_CONST uint SC_RAY_KIND_COUNT = 3u;

// ---- GPU trace kernel (shaders/trace.comp, host/gpu/gpu_tracer.cpp) ------------
// Culling modes (specialization constant SC_SPEC_CULL_MODE).
SC_CONST uint SC_CULL_NONE = 0u;
SC_CONST uint SC_CULL_LUT = 1u;      // LUT ray masks, codebook object masks
SC_CONST uint SC_CULL_LUT_RAW = 2u;  // LUT ray masks, uncompressed object masks: the
                                     // codebook buffer holds one mask per child record
// BvhChild.meta on the GPU: bits 0..7 the codebook index (SC_CODE_ALL_SET: the
// all-ones pattern), bits 8..15 the codebook table (the child's mask context,
// mask_context() in cull/codebook.h), written by the host at upload. With raw masks
// the code is SC_CODE_ALL_SET for an all-ones mask and 0 otherwise.
SC_CONST uint SC_META_CODE_MASK = 0xFFu;
SC_CONST uint SC_META_CONTEXT_SHIFT = 8u;
SC_CONST uint SC_META_CONTEXT_MASK = 0xFFu;
SC_CONST uint SC_CODE_ALL_SET = 255u;
SC_CONST uint SC_CODEBOOK_SIZE = 256u;
// The triangle-mask extension (CullConfig::triangle_masks) with a codebook: the
// codebook buffer holds, after the children's SC_MASK_CONTEXTS tables, one table per
// leaf context (SC_LEAF_CONTEXT_FIRST ..): a triangle's pattern is
// (SC_MASK_CONTEXTS + its leaf's context - SC_LEAF_CONTEXT_FIRST) * 256 + its code.
// With raw masks the triangles' own masks follow the children's (Triangle.meta).
SC_CONST uint SC_MASK_CONTEXTS = 12u;
SC_CONST uint SC_LEAF_CONTEXT_FIRST = 6u;
// Invocations per workgroup of the trace kernel.
SC_CONST uint SC_TRACE_GROUP_SIZE = 256u;
// Bindings of set 0 of every kernel that traverses: uniform texel buffers
// (gpu/texel_buffers.h, DeviceBvh). Children and triangles as RGBA32UI (2 and 3
// texels per record), codebook patterns (or raw masks) and LUT rows as RG32UI (one
// texel per 64-bit word; every pattern or row is MASK_WORDS / 2 texels). Mask data:
// codebook = one table of SC_CODEBOOK_SIZE patterns per mask context, in context
// order (pattern (context * 256 + code)); lut = face_face rows then inner_face rows
// (RayMaskLut order); every pattern or row is ceil(R^3 / 64) 64-bit words, voxel bit b
// in 32-bit word b / 32, bit b % 32.
SC_CONST uint SC_BINDING_CHILDREN = 0u;   // BvhChild[]
SC_CONST uint SC_BINDING_TRIANGLES = 1u;  // Triangle[], leaf order
SC_CONST uint SC_BINDING_CODEBOOK = 2u;   // patterns: contexts * 256 (raw masks: one per child record)
SC_CONST uint SC_BINDING_LUT = 3u;        // (face_cells + inner_cells) * face_cells rows
// Specialization constant ids of the trace kernel.
SC_CONST uint SC_SPEC_CULL_MODE = 0u;   // uint: SC_CULL_NONE | SC_CULL_LUT | SC_CULL_LUT_RAW
SC_CONST uint SC_SPEC_RES = 1u;         // uint: R of the masks
SC_CONST uint SC_SPEC_FACE_RES = 2u;    // uint: F, LUT face cells per edge
SC_CONST uint SC_SPEC_STACK_SIZE = 3u;  // uint: traversal stack entries
SC_CONST uint SC_SPEC_ANY_HIT = 4u;     // bool
SC_CONST uint SC_SPEC_TOLERANCE = 5u;   // float: mask tolerance (voxels), rounded up
SC_CONST uint SC_SPEC_SUBGROUP = 6u;    // bool: subgroup reduction of the counters
SC_CONST uint SC_SPEC_WIDTH = 7u;       // uint: children per node at most (the BVH's width)
SC_CONST uint SC_SPEC_TRIANGLE_MASKS = 8u;  // bool: the triangle-mask extension (with SC_CULL_LUT)
// TraceParams.flags
SC_CONST uint SC_TRACE_WRITE_COST = 1u;
// The counter buffer: SC_RAY_KIND_COUNT * SC_COUNTER_COUNT 64-bit counters, then two
// 64-bit error words: the rays whose traversal stack overflowed, and the invocations
// whose traversal loop the driver ended before their rays were done (lavapipe ends
// every shader loop after 65535 iterations in all, traverse.glsl).
SC_CONST uint SC_COUNTER_ERROR_WORD = SC_RAY_KIND_COUNT * SC_COUNTER_COUNT;
SC_CONST uint SC_COUNTER_LOOP_LIMIT_WORD = SC_COUNTER_ERROR_WORD + 1u;
SC_CONST uint SC_COUNTER_WORDS = SC_COUNTER_LOOP_LIMIT_WORD + 1u;

#ifdef __cplusplus
using uvec2 = glm::uvec2;
#endif
// Push constants of the trace kernel. Rays, hits, counters and costs are passed by
// device address (low, high words); the BVH and its masks are set 0 (SC_BINDING_*).
struct TraceParams {
  uvec2 rays;       // Ray[ray_count]
  uvec2 hits;       // Hit[ray_count]
  uvec2 counters;   // uint64[SC_COUNTER_WORDS]
  uvec2 cost;       // uint[ray_count] box + triangle tests, when flags & SC_TRACE_WRITE_COST
  uint ray_count;
  uint ray_kind;
  uint root;
  uint flags;
};

#ifdef __cplusplus
static_assert(sizeof(TraceParams) == 48);
static_assert(sizeof(BvhChild) == 32);
static_assert(sizeof(Triangle) == 48);
static_assert(sizeof(Ray) == 32);
static_assert(sizeof(Hit) == 16);

inline constexpr bool is_leaf(uint ref) { return (ref & SC_REF_LEAF_BIT) != 0u; }
inline constexpr uint inner_first(uint ref) { return ref & SC_INNER_FIRST_MASK; }
inline constexpr uint inner_count(uint ref) { return (ref >> SC_INNER_COUNT_SHIFT) + 1u; }
inline constexpr uint leaf_first(uint ref) { return ref & SC_LEAF_FIRST_MASK; }
inline constexpr uint leaf_count(uint ref) { return ((ref >> SC_LEAF_COUNT_SHIFT) & 0xFu) + 1u; }
inline constexpr uint make_inner_ref(uint first, uint count) {
  return first | ((count - 1u) << SC_INNER_COUNT_SHIFT);
}
inline constexpr uint make_leaf_ref(uint first, uint count) {
  return SC_REF_LEAF_BIT | first | ((count - 1u) << SC_LEAF_COUNT_SHIFT);
}
}  // namespace subcull::gpu
#undef SC_CONST
#else
bool is_leaf(uint ref) { return (ref & SC_REF_LEAF_BIT) != 0u; }
uint inner_first(uint ref) { return ref & SC_INNER_FIRST_MASK; }
uint inner_count(uint ref) { return (ref >> SC_INNER_COUNT_SHIFT) + 1u; }
uint leaf_first(uint ref) { return ref & SC_LEAF_FIRST_MASK; }
uint leaf_count(uint ref) { return ((ref >> SC_LEAF_COUNT_SHIFT) & 0xFu) + 1u; }
#endif

#endif  // SUBCULL_LAYOUT_H
