// traverse.glsl: the wide-BVH traversal (closest hit / any hit, optional subspace
// culling), shared by every kernel that traces rays: trace.comp (ray batches) and
// wf_trace.comp (the wavefront renderer's extend and connect stages). The twin of the
// C++ reference traversal (host/trace/traversal.h): the same slab test, the same nodes
// visited in the same order, the same triangle test and counters, so hits and counters
// agree bit for bit. Its shape is for SIMD-on-CPU drivers like lavapipe (where every
// lane's buffer-address load is a scalar load): children tested in straight-line slots
// and sorted in registers, the nearest child visited without a stack round trip,
// children and triangles fetched as 128-bit texels, masks as 64-bit texels (set 0,
// SC_BINDING_* of subcull_layout.h) and stack entries as 64-bit words.
//
// Needs, before inclusion: #version 460, GL_GOOGLE_include_directive,
// GL_EXT_buffer_reference(_uvec2) (for the counters), GL_KHR_shader_subgroup_basic
// and _arithmetic, and SC_FAST (1: GL_EXT_shader_explicit_arithmetic_types_int64 and
// GL_EXT_shader_atomic_int64 enabled, SC_HAS_FLOAT64 1), and shared/subcull_layout.h.
//
// Declares the specialization constants of subcull_layout.h (SC_SPEC_*): culling mode
// (with SC_CULL_NONE the mask code is dead after specialization and the driver drops
// it), R, F, stack size, any hit, tolerance, subgroup reduction, the BVH's width.
#ifndef SUBCULL_TRAVERSE_GLSL
#define SUBCULL_TRAVERSE_GLSL

layout(constant_id = 0) const uint CULL_MODE = 0u;     // SC_SPEC_CULL_MODE
layout(constant_id = 1) const uint RES = 4u;           // SC_SPEC_RES
layout(constant_id = 2) const uint FACE_RES = 4u;      // SC_SPEC_FACE_RES
layout(constant_id = 3) const uint STACK_SIZE = 64u;   // SC_SPEC_STACK_SIZE
layout(constant_id = 4) const bool ANY_HIT = false;    // SC_SPEC_ANY_HIT
layout(constant_id = 5) const float CULL_TOLERANCE = 0.03125;  // SC_SPEC_TOLERANCE
layout(constant_id = 6) const bool SUBGROUP_REDUCE = true;     // SC_SPEC_SUBGROUP
layout(constant_id = 7) const uint NODE_WIDTH = 4u;            // SC_SPEC_WIDTH
layout(constant_id = 8) const bool TRIANGLE_MASKS = false;     // SC_SPEC_TRIANGLE_MASKS
// 32-bit words per mask in the codebook and LUT rows: R^3 bits rounded up to 64-bit
// words (device_bvh.cpp packs them so), so the fast variant reads them 64 bits at a time.
const uint MASK_WORDS = (RES * RES * RES + 63u) / 64u * 2u;
// Slots of the child sort: the node width rounded up to a sorting network's size.
const uint SORT_WIDTH = NODE_WIDTH <= 2u ? 2u : (NODE_WIDTH <= 4u ? 4u : 8u);

#define SC_INF uintBitsToFloat(0x7F800000u)
// kSlabFarScale = 1 + 3 * 2^-23 (traversal.h), as bits.
#define SC_SLAB_FAR_SCALE uintBitsToFloat(0x3F800003u)

// The BVH and its masks (DeviceBvh uploads them; layouts in subcull_layout.h).
layout(set = 0, binding = SC_BINDING_CHILDREN) uniform usamplerBuffer sc_children;    // 2 texels per child
layout(set = 0, binding = SC_BINDING_TRIANGLES) uniform usamplerBuffer sc_triangles;  // 3 per triangle
layout(set = 0, binding = SC_BINDING_CODEBOOK) uniform usamplerBuffer sc_codebook;    // 64-bit texels
layout(set = 0, binding = SC_BINDING_LUT) uniform usamplerBuffer sc_lut;              // 64-bit texels
#if SC_FAST
layout(buffer_reference, std430, buffer_reference_align = 8) buffer CounterBuf { uint64_t v[]; };
#else
layout(buffer_reference, std430, buffer_reference_align = 8) buffer CounterBuf { uint v[]; };
#endif

struct SlabRay {
  vec3 origin;
  vec3 inv_dir;
  bool near_is_hi[3];
};

SlabRay make_slab_ray(Ray ray) {
  SlabRay r;
  r.origin = ray.origin;
  for (int a = 0; a < 3; ++a) {
    // 1.0f / d as in C++, with the IEEE result for +-0 spelled out (+-inf by the sign
    // bit) so it does not depend on the device's division by zero.
    const float d = ray.dir[a];
    precise float inv = 1.0 / d;
    if (d == 0.0) inv = (floatBitsToUint(d) & 0x80000000u) != 0u ? -SC_INF : SC_INF;
    r.inv_dir[a] = inv;
    r.near_is_hi[a] = inv < 0.0;
  }
  return r;
}

// The entry and exit distances of the three slabs, t_far before kSlabFarScale (the
// culling lookup needs it unscaled, as RayCuller computes it).
void slab_distances(SlabRay r, vec3 lo, vec3 hi, out vec3 t_near, out vec3 t_far) {
  for (int a = 0; a < 3; ++a) {
    const float near_plane = r.near_is_hi[a] ? hi[a] : lo[a];
    const float far_plane = r.near_is_hi[a] ? lo[a] : hi[a];
    precise float tn = (near_plane - r.origin[a]) * r.inv_dir[a];
    precise float tf = (far_plane - r.origin[a]) * r.inv_dir[a];
    t_near[a] = tn;
    t_far[a] = tf;
  }
}

// intersect_box() of traversal.h from the slab distances; comparisons are false for
// NaN, so a NaN slab leaves the interval unchanged.
bool intersect_slabs(vec3 t_near, vec3 t_far, float tmin, float tmax, out float t_entry, out float t_exit) {
  precise float t0 = tmin;
  precise float t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    precise float tf = t_far[a] * SC_SLAB_FAR_SCALE;
    t0 = t_near[a] > t0 ? t_near[a] : t0;
    t1 = tf < t1 ? tf : t1;
  }
  t_entry = t0;
  t_exit = t1;
  return t0 <= t1;
}

bool intersect_box(SlabRay r, vec3 lo, vec3 hi, float tmin, float tmax, out float t_entry,
                   out float t_exit) {
  vec3 t_near, t_far;
  slab_distances(r, lo, hi, t_near, t_far);
  return intersect_slabs(t_near, t_far, tmin, tmax, t_entry, t_exit);
}

#include "triangle_test.glsl"
#include "cull_lut.glsl"

// Adds this subgroup's sum of `value` to 64-bit counter `index`. Every invocation of
// the subgroup must call it (no early return before it).
void add_counter(CounterBuf counters, uint index, uint value) {
  uint sum = value;
  bool writer = true;
  if (SUBGROUP_REDUCE) {
    sum = subgroupAdd(value);
    writer = subgroupElect();
  }
  if (writer && sum != 0u) {
#if SC_FAST
    atomicAdd(counters.v[index], uint64_t(sum));
#else
    const uint old = atomicAdd(counters.v[2u * index], sum);
    if (old + sum < old) atomicAdd(counters.v[2u * index + 1u], 1u);  // carry
#endif
  }
}

// What one ray's traversal did (the SC_COUNTER_* of one ray).
struct TraversalCounts {
  uint nodes, box_tests, box_hits, culled, tri_tests, tri_hits;
  bool overflow;      // the stack overflowed (the traversal stopped early)
  bool loop_limited;  // the driver's loop limit cut the traversal (loop_limit_reached())
};

TraversalCounts no_traversal() {
  TraversalCounts c;
  c.nodes = 0u;
  c.box_tests = 0u;
  c.box_hits = 0u;
  c.culled = 0u;
  c.tri_tests = 0u;
  c.tri_hits = 0u;
  c.overflow = false;
  c.loop_limited = false;
  return c;
}

// Loads on lavapipe: a texel fetch reads a whole 128-bit texel per lane, where a
// buffer-address load is one scalar load per lane and per component; the stack (a
// local array) is read in 64-bit entries when the device has 64-bit integers.
void load_child(uint index, out vec3 lo, out vec3 hi, out uint ref, out uint meta) {
  const uvec4 a = texelFetch(sc_children, int(2u * index));
  const uvec4 b = texelFetch(sc_children, int(2u * index + 1u));
  lo = uintBitsToFloat(a.xyz);
  ref = a.w;
  hi = uintBitsToFloat(b.xyz);
  meta = b.w;
}

void load_triangle(uint index, out vec3 v0, out vec3 v1, out vec3 v2, out uint prim, out uint meta) {
  const uvec4 a = texelFetch(sc_triangles, int(3u * index));
  const uvec4 b = texelFetch(sc_triangles, int(3u * index + 1u));
  const uvec4 c = texelFetch(sc_triangles, int(3u * index + 2u));
  v0 = uintBitsToFloat(a.xyz);
  prim = a.w;
  v1 = uintBitsToFloat(b.xyz);
  v2 = uintBitsToFloat(c.xyz);
  meta = c.w;
}

#if SC_FAST
#define SC_STACK_ENTRY uint64_t
#define SC_STACK_PACK(ref, t) packUint2x32(uvec2(ref, floatBitsToUint(t)))
#define SC_STACK_REF(e) unpackUint2x32(e).x
#define SC_STACK_T(e) uintBitsToFloat(unpackUint2x32(e).y)
#else
#define SC_STACK_ENTRY uvec2
#define SC_STACK_PACK(ref, t) uvec2(ref, floatBitsToUint(t))
#define SC_STACK_REF(e) (e).x
#define SC_STACK_T(e) uintBitsToFloat((e).y)
#endif

// One slot of a node's child sort: the child's entry t, its sort key (the child's index
// if the ray hit its box, SC_MAX_WIDTH + index if not: absent or missed slots keep
// t = +inf and sort after every hit child) and its ref (with culling: its record). The
// slots are separate variables (every index below is a literal), so the driver keeps
// them in registers.
void sort_slots(inout float ta, inout uint ka, inout uint ra, inout float tb, inout uint kb, inout uint rb) {
  if (tb < ta || (tb == ta && kb < ka)) {
    const float t = ta;
    ta = tb;
    tb = t;
    const uint k = ka;
    ka = kb;
    kb = k;
    const uint r = ra;
    ra = rb;
    rb = r;
  }
}
#define SC_SORT(a, b) sort_slots(slot_t[a], slot_k[a], slot_r[a], slot_t[b], slot_k[b], slot_r[b])

// lavapipe ends a shader's loops after 65535 iterations in all (of every loop, counted
// per SIMD group of 8 invocations), silently: from then on every loop exits after one
// pass. A ray cut so would come back as if finished, so after its traversal this test
// runs a loop of `two` passes (2, from a value the compiler cannot fold), which then
// runs one.
bool loop_limit_reached(uint two) {
  uint passes = 0u;
  for (uint k = 0u; k < two; ++k) ++passes;
  return passes != two;
}

// Closest hit, or with ANY_HIT the first hit found (t, prim, u, v of that triangle;
// prim == SC_NO_HIT and t = +inf on a miss). Hit.prim is the scene triangle index.
//
// The same visits as the C++ traversal (traversal.h): children by entry distance, ties
// in child order (the sort's keys make the order total, so a sorting network gives
// the stable sort's result), the nearest visited next, the others pushed farthest first.
// With culling, a child is looked up when its turn comes (as traversal.h explains):
// the stack and the next slot hold child records, and a visit reads the record again.
Hit traverse_bvh(Ray ray, uint root, inout TraversalCounts c) {
  Hit hit;
  hit.t = SC_INF;
  hit.prim = SC_NO_HIT;
  hit.u = 0.0;
  hit.v = 0.0;
  const SlabRay slab = make_slab_ray(ray);
  const WatertightRay wray = make_watertight_ray(ray.origin, ray.dir);
  float tmax = ray.tmax;

  SC_STACK_ENTRY stack[STACK_SIZE];
  uint size = 0u;
  // The next node, when it comes straight from its parent (the nearest hit child)
  // rather than from the stack: its entry t passed the box test against the current
  // tmax, so the stack's "closer hit since the push" check could not reject it.
  uint next_ref = root;
  float next_t = 0.0;
  bool next_is_record = false;  // culling: next_ref is a child record (the root is not)
  bool has_next = true;
  bool done = false;
  uint nodes = 0u, box_tests = 0u, box_hits = 0u, culled = 0u, tri_tests = 0u, tri_hits = 0u;
  while ((has_next || size > 0u) && !done) {
    uint ref = next_ref;
    float t_visit = next_t;
    bool is_record = next_is_record;
    if (has_next) {
      has_next = false;
    } else {
      --size;
      const SC_STACK_ENTRY e = stack[size];
      ref = SC_STACK_REF(e);
      t_visit = SC_STACK_T(e);
      is_record = CULL_MODE != SC_CULL_NONE;
      if (t_visit > tmax) continue;  // a closer hit was found since the push
    }
    // Culling point: the child's mask against the ray's LUT row (keep_child() finds the
    // row from the child's record, read again). With triangle masks a kept leaf keeps
    // that row for its triangles (RayCuller::keep_triangle()).
    bool leaf_row_usable = false;
    uint leaf_row = 0u, leaf_context = 0u;
    if (CULL_MODE != SC_CULL_NONE && is_record) {
      BvhChild child;
      load_child(ref, child.lo, child.hi, child.ref, child.meta);
      if (!keep_child(slab, ray.dir, ray.tmin, child, ref, leaf_row_usable, leaf_row)) {
        ++culled;
        continue;
      }
      if (TRIANGLE_MASKS) leaf_context = (child.meta >> SC_META_CONTEXT_SHIFT) & SC_META_CONTEXT_MASK;
      ref = child.ref;
    }

    if (is_leaf(ref)) {
      const uint first = leaf_first(ref);
      const uint end = first + leaf_count(ref);
      tri_tests += end - first;
      for (uint i = first; i < end; ++i) {
        vec3 v0, v1, v2;
        uint prim, meta;
        load_triangle(i, v0, v1, v2, prim, meta);
        // The triangle-mask extension: a triangle whose mask the leaf's row misses is
        // not tested (nor counted).
        if (TRIANGLE_MASKS && leaf_row_usable && !row_meets_pattern(leaf_row, triangle_pattern(leaf_context, meta))) {
          --tri_tests;
          continue;
        }
        float t, u, v;
        if (!intersect_triangle(wray, v0, v1, v2, ray.tmin, tmax, t, u, v)) continue;
        ++tri_hits;
        tmax = t;
        hit.t = t;
        hit.prim = prim;
        hit.u = u;
        hit.v = v;
        if (ANY_HIT) {
          tri_tests -= end - 1u - i;  // the leaf's later triangles are not tested
          done = true;
          break;
        }
      }
      continue;
    }

    ++nodes;
    const uint first = inner_first(ref);
    const uint count = inner_count(ref);
    box_tests += count;
    float slot_t[SC_MAX_WIDTH];
    uint slot_k[SC_MAX_WIDTH];
    uint slot_r[SC_MAX_WIDTH];
    uint hit_count = 0u;
#define SC_TEST_CHILD(s)                                                                    \
    if (s < SORT_WIDTH) {                                                                   \
      slot_t[s] = SC_INF;                                                                   \
      slot_k[s] = SC_MAX_WIDTH + s;                                                         \
      slot_r[s] = 0u;                                                                       \
      if (s < count) {                                                                      \
        BvhChild child;                                                                     \
        load_child(first + s, child.lo, child.hi, child.ref, child.meta);                   \
        vec3 t_near, t_far;                                                                 \
        slab_distances(slab, child.lo, child.hi, t_near, t_far);                            \
        float t_entry, t_exit;                                                              \
        if (intersect_slabs(t_near, t_far, ray.tmin, tmax, t_entry, t_exit)) {              \
          ++box_hits;                                                                       \
          slot_t[s] = t_entry;                                                              \
          slot_k[s] = s;                                                                    \
          slot_r[s] = CULL_MODE == SC_CULL_NONE ? child.ref : first + s;                    \
          ++hit_count;                                                                      \
        }                                                                                   \
      }                                                                                     \
    }
    SC_TEST_CHILD(0u) SC_TEST_CHILD(1u) SC_TEST_CHILD(2u) SC_TEST_CHILD(3u)
    SC_TEST_CHILD(4u) SC_TEST_CHILD(5u) SC_TEST_CHILD(6u) SC_TEST_CHILD(7u)
#undef SC_TEST_CHILD
    if (hit_count == 0u) continue;
    if (SORT_WIDTH == 2u) {
      SC_SORT(0, 1);
    } else if (SORT_WIDTH == 4u) {
      SC_SORT(0, 1); SC_SORT(2, 3); SC_SORT(0, 2); SC_SORT(1, 3); SC_SORT(1, 2);
    } else {
      // Batcher's odd-even merge sort of 8.
      SC_SORT(0, 1); SC_SORT(2, 3); SC_SORT(4, 5); SC_SORT(6, 7);
      SC_SORT(0, 2); SC_SORT(1, 3); SC_SORT(4, 6); SC_SORT(5, 7);
      SC_SORT(1, 2); SC_SORT(5, 6);
      SC_SORT(0, 4); SC_SORT(1, 5); SC_SORT(2, 6); SC_SORT(3, 7);
      SC_SORT(2, 4); SC_SORT(3, 5);
      SC_SORT(1, 2); SC_SORT(3, 4); SC_SORT(5, 6);
    }
    // BvhStats::max_stack bounds the depth; the check only guards memory should a
    // tree break that bound.
    if (size + hit_count - 1u > STACK_SIZE) {
      c.overflow = true;
      break;
    }
#define SC_PUSH(s)                                                   \
    if (s < SORT_WIDTH && s < hit_count) {                           \
      stack[size] = SC_STACK_PACK(slot_r[s], slot_t[s]);             \
      ++size;                                                        \
    }
    SC_PUSH(7u) SC_PUSH(6u) SC_PUSH(5u) SC_PUSH(4u) SC_PUSH(3u) SC_PUSH(2u) SC_PUSH(1u)
#undef SC_PUSH
    next_ref = slot_r[0];
    next_t = slot_t[0];
    next_is_record = CULL_MODE != SC_CULL_NONE;
    has_next = true;
  }
  // The root is an inner node: bit 31 of its reference is 0.
  if (loop_limit_reached(2u + (root >> 31))) c.loop_limited = true;
  c.nodes += nodes;
  c.box_tests += box_tests;
  c.box_hits += box_hits;
  c.culled += culled;
  c.tri_tests += tri_tests;
  c.tri_hits += tri_hits;
  return hit;
}


// Adds one ray's counts (or nothing, for an invocation without a ray) to the counters
// of `ray_kind`, reduced over the subgroup. Every invocation must call it.
void add_traversal_counters(CounterBuf counters, uint ray_kind, bool has_ray, TraversalCounts c) {
  const uint base = ray_kind * SC_COUNTER_COUNT;
  add_counter(counters, base + SC_COUNTER_RAYS, has_ray ? 1u : 0u);
  add_counter(counters, base + SC_COUNTER_NODES_VISITED, c.nodes);
  add_counter(counters, base + SC_COUNTER_BOX_TESTS, c.box_tests);
  add_counter(counters, base + SC_COUNTER_BOX_HITS, c.box_hits);
  add_counter(counters, base + SC_COUNTER_CHILDREN_CULLED, c.culled);
  add_counter(counters, base + SC_COUNTER_TRI_TESTS, c.tri_tests);
  add_counter(counters, base + SC_COUNTER_TRI_HITS, c.tri_hits);
  add_counter(counters, SC_COUNTER_ERROR_WORD, c.overflow ? 1u : 0u);
  add_counter(counters, SC_COUNTER_LOOP_LIMIT_WORD, c.loop_limited ? 1u : 0u);
}

#endif  // SUBCULL_TRAVERSE_GLSL
