// traverse.glsl: the wide-BVH traversal (closest hit / any hit, optional subspace
// culling), shared by every kernel that traces rays: trace.comp (ray batches) and
// wf_trace.comp (the wavefront renderer's extend and connect stages). The exact mirror
// of the C++ reference traversal (host/trace/traversal.h): the same slab test, child
// order, stack discipline, triangle test and counters, so hits and counters agree bit
// for bit.
//
// Needs, before inclusion: #version 460, GL_GOOGLE_include_directive,
// GL_EXT_buffer_reference(_uvec2), GL_KHR_shader_subgroup_basic and _arithmetic, and
// SC_FAST (1: GL_EXT_shader_explicit_arithmetic_types_int64 and
// GL_EXT_shader_atomic_int64 enabled, SC_HAS_FLOAT64 1), and shared/subcull_layout.h.
//
// Declares the specialization constants of subcull_layout.h (SC_SPEC_*): culling mode
// (with SC_CULL_NONE the mask code is dead after specialization and the driver drops
// it), R, F, stack size, any hit, tolerance, subgroup reduction.
#ifndef SUBCULL_TRAVERSE_GLSL
#define SUBCULL_TRAVERSE_GLSL

layout(constant_id = 0) const uint CULL_MODE = 0u;     // SC_SPEC_CULL_MODE
layout(constant_id = 1) const uint RES = 4u;           // SC_SPEC_RES
layout(constant_id = 2) const uint FACE_RES = 4u;      // SC_SPEC_FACE_RES
layout(constant_id = 3) const uint STACK_SIZE = 64u;   // SC_SPEC_STACK_SIZE
layout(constant_id = 4) const bool ANY_HIT = false;    // SC_SPEC_ANY_HIT
layout(constant_id = 5) const float CULL_TOLERANCE = 0.03125;  // SC_SPEC_TOLERANCE
layout(constant_id = 6) const bool SUBGROUP_REDUCE = true;     // SC_SPEC_SUBGROUP
const uint MASK_WORDS = (RES * RES * RES + 31u) / 32u;

#define SC_INF uintBitsToFloat(0x7F800000u)
// kSlabFarScale = 1 + 3 * 2^-23 (traversal.h), as bits.
#define SC_SLAB_FAR_SCALE uintBitsToFloat(0x3F800003u)

layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer ChildBuf { BvhChild v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TriangleBuf { Triangle v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer WordBuf { uint v[]; };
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

// intersect_box() of traversal.h; comparisons are false for NaN, so a NaN slab leaves
// the interval unchanged.
bool intersect_box(SlabRay r, vec3 lo, vec3 hi, float tmin, float tmax, out float t_entry,
                   out float t_exit) {
  precise float t0 = tmin;
  precise float t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    const float near_plane = r.near_is_hi[a] ? hi[a] : lo[a];
    const float far_plane = r.near_is_hi[a] ? lo[a] : hi[a];
    precise float t_near = (near_plane - r.origin[a]) * r.inv_dir[a];
    precise float t_far = (far_plane - r.origin[a]) * r.inv_dir[a] * SC_SLAB_FAR_SCALE;
    t0 = t_near > t0 ? t_near : t0;
    t1 = t_far < t1 ? t_far : t1;
  }
  t_entry = t0;
  t_exit = t1;
  return t0 <= t1;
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
  bool overflow;  // the stack overflowed (the traversal stopped early)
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
  return c;
}

// Closest hit, or with ANY_HIT the first hit found (t, prim, u, v of that triangle;
// prim == SC_NO_HIT and t = +inf on a miss). Hit.prim is the scene triangle index.
Hit traverse_bvh(Ray ray, uint root, ChildBuf children, TriangleBuf triangles, WordBuf codebook, WordBuf lut,
                 inout TraversalCounts c) {
  Hit hit;
  hit.t = SC_INF;
  hit.prim = SC_NO_HIT;
  hit.u = 0.0;
  hit.v = 0.0;
  const SlabRay slab = make_slab_ray(ray);
  const WatertightRay wray = make_watertight_ray(ray.origin, ray.dir);
  float tmax = ray.tmax;

  uint stack_ref[STACK_SIZE];
  float stack_t[STACK_SIZE];
  uint size = 0u;
  stack_ref[size] = root;
  stack_t[size] = ray.tmin;
  ++size;
  bool done = false;
  while (size > 0u && !done) {
    --size;
    const uint ref = stack_ref[size];
    if (stack_t[size] > tmax) continue;  // a closer hit was found since the push

    if (is_leaf(ref)) {
      const uint first = leaf_first(ref);
      const uint end = first + leaf_count(ref);
      for (uint i = first; i < end; ++i) {
        const Triangle tri = triangles.v[i];
        ++c.tri_tests;
        float t, u, v;
        if (!intersect_triangle(wray, tri.v0, tri.v1, tri.v2, ray.tmin, tmax, t, u, v)) continue;
        ++c.tri_hits;
        tmax = t;
        hit.t = t;
        hit.prim = tri.prim;
        hit.u = u;
        hit.v = v;
        if (ANY_HIT) {
          done = true;
          break;
        }
      }
      continue;
    }

    ++c.nodes;
    const uint first = inner_first(ref);
    const uint count = inner_count(ref);
    uint kept_ref[SC_MAX_WIDTH];
    float kept_t[SC_MAX_WIDTH];
    uint kept_count = 0u;
    for (uint i = 0u; i < count; ++i) {
      const BvhChild child = children.v[first + i];
      ++c.box_tests;
      float t_entry, t_exit;
      if (!intersect_box(slab, child.lo, child.hi, ray.tmin, tmax, t_entry, t_exit)) continue;
      ++c.box_hits;
      if (CULL_MODE == SC_CULL_LUT) {
        if (!keep_child(slab, ray.dir, child, t_entry, codebook, lut)) {
          ++c.culled;
          continue;
        }
      }
      // Stable insertion by entry distance.
      uint j = kept_count++;
      for (; j > 0u && kept_t[j - 1u] > t_entry; --j) {
        kept_ref[j] = kept_ref[j - 1u];
        kept_t[j] = kept_t[j - 1u];
      }
      kept_ref[j] = child.ref;
      kept_t[j] = t_entry;
    }
    // Farthest first, so the nearest is popped next. BvhStats::max_stack bounds the
    // depth; the check only guards memory should a tree break that bound.
    if (size + kept_count > STACK_SIZE) {
      c.overflow = true;
      break;
    }
    for (uint j = kept_count; j-- > 0u;) {
      stack_ref[size] = kept_ref[j];
      stack_t[size] = kept_t[j];
      ++size;
    }
  }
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
}

#endif  // SUBCULL_TRAVERSE_GLSL
