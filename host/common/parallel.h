// parallel.h: a minimal parallel-for over an index range, in contiguous chunks, and the
// two pieces every multithreaded loop here uses so that a failure on one thread (say,
// std::bad_alloc on a scene too large for the machine) reaches the caller as that
// exception instead of std::terminate, a use of a dead stack frame or a hang.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <new>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "common/thread_team.h"

namespace subcull {

inline std::uint32_t resolve_threads(std::uint32_t threads) {
  return threads ? threads : std::max(1u, std::thread::hardware_concurrency());
}

// The first exception thrown by any of several threads, kept until they are joined.
class FirstError {
 public:
  // Calls f(); an exception it throws is kept (the first one) instead of propagating.
  template <typename F>
  void run(F&& f) noexcept {
    try {
      f();
    } catch (...) {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
      failed_.store(true, std::memory_order_relaxed);
    }
  }
  // Whether some run() has thrown: loops stop handing out work once it is true.
  bool failed() const { return failed_.load(std::memory_order_relaxed); }
  // Rethrows the kept exception, if any. Call it once every thread has been joined.
  void rethrow() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::mutex mutex_;
  std::exception_ptr error_;
  std::atomic<bool> failed_{false};
};

// Threads joined by the destructor, so that no exit from the scope that started them,
// an exception included, leaves one running on that scope's variables.
class ThreadGroup {
 public:
  explicit ThreadGroup(std::size_t capacity = 0) { threads_.reserve(capacity); }
  ~ThreadGroup() { join(); }
  ThreadGroup(const ThreadGroup&) = delete;
  ThreadGroup& operator=(const ThreadGroup&) = delete;

  // Starts f on a new thread. False, with nothing started, when the system has no
  // thread to give, or no memory for one (the caller's other threads then take its
  // share of the work). Never throws: a team half started must still be stopped.
  template <typename F>
  bool start(F&& f) noexcept {
    try {
      threads_.emplace_back(std::forward<F>(f));
      return true;
    } catch (const std::system_error&) {
      return false;
    } catch (const std::bad_alloc&) {
      return false;
    }
  }
  std::size_t size() const { return threads_.size(); }
  void join() {
    for (std::thread& t : threads_)
      if (t.joinable()) t.join();
    threads_.clear();
  }

 private:
  std::vector<std::thread> threads_;
};

// Calls body(begin, end, thread_index) on chunks of [0, count); chunks are handed out
// dynamically so uneven work balances. thread_index < resolve_threads(threads). The
// threads are the shared workers (thread_team.h). The first exception of any call is
// rethrown once every thread has stopped; the threads take no new chunk after it.
template <typename Body>
void parallel_for(std::size_t count, std::size_t chunk, std::uint32_t threads, Body&& body) {
  chunk = std::max<std::size_t>(chunk, 1);
  const std::uint32_t n =
      std::uint32_t(std::min<std::size_t>(resolve_threads(threads), (count + chunk - 1) / chunk));
  if (n <= 1) {
    for (std::size_t begin = 0; begin < count; begin += chunk) body(begin, std::min(count, begin + chunk), 0u);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  ThreadTeam team(n);
  team.run([&](std::uint32_t t) {
    try {
      for (std::size_t begin; !failed.load(std::memory_order_relaxed) && (begin = next.fetch_add(chunk)) < count;)
        body(begin, std::min(count, begin + chunk), t);
    } catch (...) {
      failed.store(true, std::memory_order_relaxed);
      throw;
    }
  });
}

}  // namespace subcull
