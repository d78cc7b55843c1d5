// cpu_tracer.h: the C++ reference traversal, the oracle for the GPU kernels.
//
// Closest hit and any hit over the wide BVH, nearest child first, with the
// watertight ray/triangle test of Woop, Benthin and Wald (2013).
#pragma once
#include <cstdint>
#include <span>

#include "bvh/bvh.h"
#include "subcull_layout.h"

namespace subcull {

// The same counters, in the same order, as the GPU's (SC_COUNTER_*).
struct TraceCounters {
  std::uint64_t rays = 0;
  std::uint64_t nodes_visited = 0;
  std::uint64_t box_tests = 0;
  std::uint64_t box_hits = 0;
  std::uint64_t children_culled = 0;
  std::uint64_t tri_tests = 0;
  std::uint64_t tri_hits = 0;

  std::uint64_t intersections() const { return box_tests + tri_tests; }
  TraceCounters& operator+=(const TraceCounters& o);
  bool operator==(const TraceCounters&) const = default;
};

// Hit.prim is the index into Scene::triangles (bvh.triangles[i].prim), not the
// leaf-order index; SC_NO_HIT and t = +inf on a miss.
gpu::Hit closest_hit(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters);
bool any_hit(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters);

// Multi-threaded over the batch; counters summed over all rays.
void closest_hits(const WideBvh& bvh, std::span<const gpu::Ray> rays, std::span<gpu::Hit> hits,
                  TraceCounters& counters, std::uint32_t threads = 0);
void any_hits(const WideBvh& bvh, std::span<const gpu::Ray> rays, std::span<std::uint8_t> occluded,
              TraceCounters& counters, std::uint32_t threads = 0);

}  // namespace subcull
