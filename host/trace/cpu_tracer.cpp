// cpu_tracer.cpp: closest and any hit, one ray or a batch over threads.
#include "trace/cpu_tracer.h"

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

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

// Runs trace(i, counters) for every i < count on `threads` threads (0: all), in
// chunks handed out in order; adds every thread's counters to `total`.
template <typename Trace>
void parallel_trace(std::size_t count, std::uint32_t threads, TraceCounters& total, const Trace& trace) {
  constexpr std::size_t kChunk = 256;
  const std::size_t chunks = (count + kChunk - 1) / kChunk;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(threads, chunks);

  std::atomic<std::size_t> next{0};
  std::vector<TraceCounters> partial(std::max<std::size_t>(workers, 1));
  auto worker = [&](std::size_t w) {
    for (std::size_t c; (c = next.fetch_add(1)) < chunks;) {
      const std::size_t end = std::min(count, (c + 1) * kChunk);
      for (std::size_t i = c * kChunk; i < end; ++i) trace(i, partial[w]);
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(worker, w);
  worker(0);
  for (std::thread& t : pool) t.join();
  for (const TraceCounters& p : partial) total += p;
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
