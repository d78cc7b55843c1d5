// parallel.h: a minimal parallel-for over an index range, in contiguous chunks.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace subcull {

inline std::uint32_t resolve_threads(std::uint32_t threads) {
  return threads ? threads : std::max(1u, std::thread::hardware_concurrency());
}

// Calls body(begin, end, thread_index) on chunks of [0, count); chunks are handed out
// dynamically so uneven work balances. thread_index < resolve_threads(threads).
template <typename Body>
void parallel_for(std::size_t count, std::size_t chunk, std::uint32_t threads, Body&& body) {
  chunk = std::max<std::size_t>(chunk, 1);
  const std::uint32_t n =
      std::uint32_t(std::min<std::size_t>(resolve_threads(threads), (count + chunk - 1) / chunk));
  std::atomic<std::size_t> next{0};
  auto worker = [&](std::uint32_t t) {
    for (std::size_t begin; (begin = next.fetch_add(chunk)) < count;)
      body(begin, std::min(count, begin + chunk), t);
  };
  if (n <= 1) {
    if (count) worker(0);
    return;
  }
  std::vector<std::thread> pool;
  for (std::uint32_t t = 1; t < n; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (std::thread& th : pool) th.join();
}

}  // namespace subcull
