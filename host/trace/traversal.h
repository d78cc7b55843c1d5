// traversal.h: the stack-based wide-BVH traversal behind closest_hit() and any_hit(),
// with a hook for child culling.
//
// Per inner node: slab-test every child box against [tmin, current tmax], sort the hit
// children by entry distance (insertion sort, ties in slot order) and push them
// farthest first, so the nearest is popped next. Leaf children are pushed like inner
// ones; popping a leaf tests its triangles. A popped entry whose entry distance exceeds
// the current tmax is skipped; otherwise the child is offered to the ChildFilter (the
// culling step) before it is visited.
//
// Culling when a child's turn comes, not when it is pushed, visits the same nodes and
// triangles (a culled child is skipped either way, and skipping changes neither tmax
// nor the order of the others), but a child that a closer hit skips costs no lookup;
// on SIMD hardware it is also one lookup per step of the loop instead of one per child
// slot. children_culled counts the children culled when their turn came. The GPU
// kernels mirror this order and these counters exactly.
#pragma once
#include <array>
#include <cassert>
#include <cstdint>
#include <limits>

#include "bvh/bvh.h"
#include "subcull_layout.h"
#include "trace/cpu_tracer.h"
#include "trace/triangle_test.h"

namespace subcull {

// ChildFilter: bool(std::uint32_t child_record, float t_entry, float t_exit), called for
// every child whose box the ray hits when it is popped and not skipped by the tmax
// check (with the box test's distances from the push); false culls the child (counted
// in children_culled). child_record indexes bvh.children. A filter may also have
// bool keep_triangle(std::uint32_t leaf_record, std::uint32_t triangle), asked before
// each triangle test of a leaf it kept (leaf_record kNoRecord for a root leaf); false
// skips the test (uncounted).
struct KeepAllChildren {
  bool operator()(std::uint32_t, float, float) const { return true; }
};

// Per-ray constants of the slab test.
//
// Zero direction components: inv_dir = 1/d is +inf or -inf (for -0), and the near
// plane is chosen by the sign of inv_dir, so (near - o) * inv_dir is -inf or +inf,
// or NaN when the origin lies exactly on the plane (0 * inf). The interval updates
// below are comparisons that are false for NaN, so a NaN slab leaves the interval
// unchanged: a ray inside or on a slab it runs parallel to is not constrained by it,
// one outside it gets an empty interval from the infinite bound. The far distance is
// scaled up by 1 + 2 gamma(3) (pbrt's conservative slab test) so rounding cannot
// lose a box that the ray passes through.
struct SlabRay {
  glm::vec3 origin;
  glm::vec3 inv_dir;
  int near_is_hi[3];  // 1 where inv_dir < 0: the near plane is the box's hi

  explicit SlabRay(const gpu::Ray& ray) : origin(ray.origin) {
    for (int a = 0; a < 3; ++a) {
      inv_dir[a] = 1.0f / ray.dir[a];
      near_is_hi[a] = inv_dir[a] < 0.0f ? 1 : 0;
    }
  }
};

// 1 + 2 gamma(3), gamma(n) = n u / (1 - n u), u = 2^-24: 1 + 3 * 2^-23 in float.
inline constexpr float kSlabFarScale = 1.0f + 3.0f / 8388608.0f;

// True when the box overlaps the segment [t_entry, t_exit] within [tmin, tmax].
inline bool intersect_box(const SlabRay& r, const gpu::BvhChild& box, float tmin, float tmax,
                          float& t_entry, float& t_exit) {
  float t0 = tmin, t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    const float near_plane = r.near_is_hi[a] ? box.hi[a] : box.lo[a];
    const float far_plane = r.near_is_hi[a] ? box.lo[a] : box.hi[a];
    const float t_near = (near_plane - r.origin[a]) * r.inv_dir[a];
    const float t_far = (far_plane - r.origin[a]) * r.inv_dir[a] * kSlabFarScale;
    t0 = t_near > t0 ? t_near : t0;  // NaN: no change
    t1 = t_far < t1 ? t_far : t1;
  }
  t_entry = t0;
  t_exit = t1;
  return t0 <= t1;
}

namespace detail {

struct StackEntry {
  std::uint32_t ref;
  float t_entry, t_exit;  // the box test's interval when pushed
  std::uint32_t record;   // the child record (kNoRecord: the root)
};

// Traverses for the closest hit (kAnyHit = false; fills hit) or any hit (returns at
// the first triangle hit). Returns whether a triangle was hit.
template <bool kAnyHit, typename ChildFilter>
bool traverse(const WideBvh& bvh, const gpu::Ray& ray, ChildFilter&& filter, TraceCounters& counters,
              gpu::Hit& hit) {
  ++counters.rays;
  hit = {std::numeric_limits<float>::infinity(), gpu::SC_NO_HIT, 0.0f, 0.0f};
  const SlabRay slab(ray);
  const WatertightRay wray(ray.origin, ray.dir);
  float tmax = ray.tmax;
  bool found = false;
  if (bvh.children.empty()) return false;  // not built

  // build_wide_bvh bounds the stack (BvhStats::max_stack <= kMaxTraversalStack).
  std::array<StackEntry, kMaxTraversalStack> stack;
  std::uint32_t size = 0;
  stack[size++] = {bvh.root, ray.tmin, tmax, kNoRecord};
  while (size > 0) {
    const StackEntry entry = stack[--size];
    if (entry.t_entry > tmax) continue;  // a closer hit was found since the push
    // ---- Culling point: the filter may drop a child whose box the ray hits. ----
    if (entry.record != kNoRecord && !filter(entry.record, entry.t_entry, entry.t_exit)) {
      ++counters.children_culled;
      continue;
    }

    if (gpu::is_leaf(entry.ref)) {  // a leaf child, pushed like any node: test its triangles
      const std::uint32_t first = gpu::leaf_first(entry.ref);
      const std::uint32_t end = first + gpu::leaf_count(entry.ref);
      for (std::uint32_t i = first; i < end; ++i) {
        // The triangle-mask extension's hook (RayCuller::keep_triangle()): a triangle
        // the ray cannot meet is not tested (traverse.glsl: TRIANGLE_MASKS).
        if constexpr (requires { filter.keep_triangle(entry.record, i); })
          if (!filter.keep_triangle(entry.record, i)) continue;
        const gpu::Triangle& tri = bvh.triangles[i];
        ++counters.tri_tests;
        float t, u, v;
        if (!intersect_triangle(wray, tri.v0, tri.v1, tri.v2, ray.tmin, tmax, t, u, v)) continue;
        ++counters.tri_hits;
        found = true;
        if constexpr (kAnyHit) return true;
        tmax = t;
        hit = {t, tri.prim, u, v};
      }
      continue;
    }

    ++counters.nodes_visited;
    const std::uint32_t first = gpu::inner_first(entry.ref);
    const std::uint32_t count = gpu::inner_count(entry.ref);
    StackEntry sorted[gpu::SC_MAX_WIDTH];  // the hit children, nearest first
    std::uint32_t hit_count = 0;
    for (std::uint32_t i = 0; i < count; ++i) {
      const gpu::BvhChild& child = bvh.children[first + i];
      ++counters.box_tests;
      float t_entry, t_exit;
      if (!intersect_box(slab, child, ray.tmin, tmax, t_entry, t_exit)) continue;
      ++counters.box_hits;
      // Stable insertion by entry distance.
      std::uint32_t j = hit_count++;
      for (; j > 0 && sorted[j - 1].t_entry > t_entry; --j) sorted[j] = sorted[j - 1];
      sorted[j] = {child.ref, t_entry, t_exit, first + i};
    }
    assert(size + hit_count <= stack.size());
    for (std::uint32_t j = hit_count; j-- > 0;) stack[size++] = sorted[j];
  }
  return found;
}

}  // namespace detail

template <typename ChildFilter>
gpu::Hit closest_hit_filtered(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters,
                              ChildFilter&& filter) {
  gpu::Hit hit;
  detail::traverse<false>(bvh, ray, filter, counters, hit);
  return hit;
}

template <typename ChildFilter>
bool any_hit_filtered(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters,
                      ChildFilter&& filter) {
  gpu::Hit hit;
  return detail::traverse<true>(bvh, ray, filter, counters, hit);
}

}  // namespace subcull
