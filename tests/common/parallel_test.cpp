// The threads of parallel_for and ThreadGroup: a failure on any thread reaches the
// caller as its own exception, after every thread has stopped touching the caller's
// variables (before this, one std::bad_alloc in a worker ended the process with
// std::terminate, and one on the calling thread left the workers running on a dead
// stack frame: a segfault under a memory limit).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "common/parallel.h"

namespace subcull {
namespace {

using namespace std::chrono_literals;

TEST(ParallelFor, AnExceptionOnAWorkerThreadReachesTheCaller) {
  std::atomic<int> calls{0};
  auto run = [&] {
    parallel_for(4000, 1, 4, [&](std::size_t, std::size_t, std::uint32_t t) {
      ++calls;
      if (t == 0) std::this_thread::sleep_for(1ms);  // leave chunks to the others
      if (t != 0) throw std::length_error("from a worker");
    });
  };
  EXPECT_THROW(run(), std::length_error);
  // The threads take no new chunk once one has failed: the calling thread, which never
  // throws, would otherwise run all 4000 chunks.
  EXPECT_LT(calls.load(), 1000);
}

TEST(ParallelFor, AnExceptionOnTheCallingThreadWaitsForTheOthers) {
  std::atomic<int> active{0}, finished{0};
  try {
    parallel_for(8, 1, 4, [&](std::size_t, std::size_t, std::uint32_t t) {
      if (t == 0) {
        // Throw while a worker is inside its chunk (waiting at most 5 s for one).
        const auto give_up = std::chrono::steady_clock::now() + 5s;
        while (active == 0 && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
        throw std::bad_alloc();
      }
      ++active;
      std::this_thread::sleep_for(20ms);  // still working when the caller's chunk throws
      ++finished;
      --active;
    });
    FAIL() << "no exception";
  } catch (const std::bad_alloc&) {
  }
  // parallel_for returned only after every worker's chunk was done.
  EXPECT_EQ(active.load(), 0);
  EXPECT_GE(finished.load(), 1);
}

TEST(ParallelFor, EveryChunkRunsOnceWhenNothingFails) {
  std::vector<std::atomic<int>> seen(1000);
  parallel_for(seen.size(), 7, 3, [&](std::size_t b, std::size_t e, std::uint32_t t) {
    EXPECT_LT(t, 3u);
    for (std::size_t i = b; i < e; ++i) ++seen[i];
  });
  for (const std::atomic<int>& s : seen) EXPECT_EQ(s.load(), 1);
}

TEST(FirstError, KeepsTheFirstAndRethrowsIt) {
  FirstError error;
  EXPECT_FALSE(error.failed());
  EXPECT_NO_THROW(error.rethrow());
  error.run([] {});
  EXPECT_FALSE(error.failed());
  error.run([] { throw std::invalid_argument("one"); });
  error.run([] { throw std::out_of_range("two"); });
  EXPECT_TRUE(error.failed());
  try {
    error.rethrow();
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "one");
  }
}

TEST(ThreadGroup, JoinsItsThreadsWhenItsScopeIsLeftByAnException) {
  std::atomic<bool> done{false};
  try {
    ThreadGroup group;
    ASSERT_TRUE(group.start([&] {
      std::this_thread::sleep_for(20ms);
      done = true;
    }));
    throw std::runtime_error("leaving the scope");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(done.load());
}

}  // namespace
}  // namespace subcull
