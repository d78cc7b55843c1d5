// cpu_tracer.cpp: closest and any hit, one ray or a batch over threads.
#include "trace/cpu_tracer.h"

#include <stdexcept>
#include <vector>

#include "common/parallel.h"
#include "trace/traversal.h"

namespace subcull {

TraceCounters& TraceCounters::operator+=(const TraceCounters& o) {
  rays += o.rays;
  nodes_visited += o.nodes_visited;
  box_tests += o.box_tests;
  box_hits += o.box_hits;
  children_culled += o.children_culled;
  tri_tests += o.tri_tests;
  tri_hits += o.tri_hits;
  return *this;
}

gpu::Hit closest_hit(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters) {
  return closest_hit_filtered(bvh, ray, counters, KeepAllChildren{});
}

bool any_hit(const WideBvh& bvh, const gpu::Ray& ray, TraceCounters& counters) {
  return any_hit_filtered(bvh, ray, counters, KeepAllChildren{});
}

namespace {

// Runs trace(i, counters) for every i < count on `threads` threads (0: all) in chunks,
// each thread into its own counters, then adds them all to `total`.
template <typename Trace>
void parallel_trace(std::size_t count, std::uint32_t threads, TraceCounters& total, const Trace& trace) {
  constexpr std::size_t kChunk = 256;
  struct alignas(64) Partial {  // one cache line each: no false sharing
    TraceCounters counters;
  };
  std::vector<Partial> partial(resolve_threads(threads));
  parallel_for(count, kChunk, threads, [&](std::size_t begin, std::size_t end, std::uint32_t t) {
    for (std::size_t i = begin; i < end; ++i) trace(i, partial[t].counters);
  });
  for (const Partial& p : partial) total += p.counters;
}

}  // namespace

void closest_hits(const WideBvh& bvh, std::span<const gpu::Ray> rays, std::span<gpu::Hit> hits,
                  TraceCounters& counters, std::uint32_t threads) {
  if (hits.size() != rays.size()) throw std::invalid_argument("closest_hits: rays and hits differ in size");
  parallel_trace(rays.size(), threads, counters, [&](std::size_t i, TraceCounters& c) {
    hits[i] = closest_hit(bvh, rays[i], c);
  });
}

void any_hits(const WideBvh& bvh, std::span<const gpu::Ray> rays, std::span<std::uint8_t> occluded,
              TraceCounters& counters, std::uint32_t threads) {
  if (occluded.size() != rays.size()) throw std::invalid_argument("any_hits: rays and occluded differ in size");
  parallel_trace(rays.size(), threads, counters, [&](std::size_t i, TraceCounters& c) {
    occluded[i] = any_hit(bvh, rays[i], c) ? 1 : 0;
  });
}

}  // namespace subcull
