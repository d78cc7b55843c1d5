// The shared workers of thread_team.h: every index of a job runs once, t = 0 on the
// caller; the workers outlive a team and serve the next one (the point of them); a team
// inside a team, or on another thread at the same time, gets threads of its own; a
// worker that went to sleep wakes for the next job.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "common/parallel.h"
#include "common/thread_team.h"

namespace subcull {
namespace {

using namespace std::chrono_literals;

// The thread ids that ran job(t), for each t, over `runs` runs of one team.
std::vector<std::set<std::thread::id>> ids_by_index(ThreadTeam& team, int runs) {
  std::vector<std::set<std::thread::id>> ids(team.size());
  std::mutex mutex;
  for (int r = 0; r < runs; ++r)
    team.run([&](std::uint32_t t) {
      std::lock_guard lock(mutex);
      ids.at(t).insert(std::this_thread::get_id());
    });
  return ids;
}

TEST(ThreadTeam, RunsEveryIndexOnceWithTheFirstOnTheCallingThread) {
  ThreadTeam team(4);
  ASSERT_EQ(team.size(), 4u);
  for (int r = 0; r < 50; ++r) {
    std::vector<std::atomic<int>> calls(team.size());
    std::thread::id first;
    team.run([&](std::uint32_t t) {
      ++calls.at(t);
      if (t == 0) first = std::this_thread::get_id();
    });
    for (const std::atomic<int>& c : calls) EXPECT_EQ(c.load(), 1);
    EXPECT_EQ(first, std::this_thread::get_id());
  }
}

TEST(ThreadTeam, TheSameWorkersServeTheNextTeam) {
  std::vector<std::set<std::thread::id>> before, after;
  {
    ThreadTeam team(3);
    ASSERT_TRUE(team.shared());
    before = ids_by_index(team, 5);
  }
  {
    ThreadTeam team(3);
    ASSERT_TRUE(team.shared());
    after = ids_by_index(team, 5);
  }
  for (std::uint32_t t = 1; t < 3; ++t) {
    EXPECT_EQ(before[t].size(), 1u) << "worker " << t << " is one thread from run to run";
    EXPECT_EQ(before[t], after[t]) << "worker " << t << " outlived its team";
    EXPECT_FALSE(before[t].contains(std::this_thread::get_id()));
  }
  EXPECT_NE(*before[1].begin(), *before[2].begin());
}

TEST(ThreadTeam, AWorkerAsleepWakesForTheNextJob) {
  ThreadTeam team(2);
  for (int r = 0; r < 3; ++r) {
    std::this_thread::sleep_for(30ms);  // longer than the workers poll
    std::atomic<int> calls{0};
    team.run([&](std::uint32_t) { ++calls; });
    EXPECT_EQ(calls.load(), 2);
  }
}

TEST(ThreadTeam, ASmallerTeamUsesOnlyItsOwnIndices) {
  { ThreadTeam wide(4); }  // leaves four workers
  ThreadTeam narrow(2);
  std::atomic<int> calls{0}, beyond{0};
  for (int r = 0; r < 20; ++r)
    narrow.run([&](std::uint32_t t) {
      ++calls;
      if (t >= 2) ++beyond;
    });
  EXPECT_EQ(calls.load(), 40);
  EXPECT_EQ(beyond.load(), 0);
}

TEST(ThreadTeam, ATeamInsideATeamGetsThreadsOfItsOwn) {
  ThreadTeam outer(2);
  ASSERT_TRUE(outer.shared());
  std::atomic<int> inner_calls{0};
  std::atomic<bool> inner_shared{false};
  outer.run([&](std::uint32_t) {
    ThreadTeam inner(3);
    if (inner.shared()) inner_shared = true;
    inner.run([&](std::uint32_t) { ++inner_calls; });
  });
  EXPECT_FALSE(inner_shared.load());
  EXPECT_EQ(inner_calls.load(), 6);
  // And parallel loops nest the same way.
  std::vector<std::atomic<int>> seen(64 * 64);
  parallel_for(64, 1, 2, [&](std::size_t b, std::size_t e, std::uint32_t) {
    for (std::size_t i = b; i < e; ++i)
      parallel_for(64, 4, 2, [&](std::size_t bb, std::size_t ee, std::uint32_t) {
        for (std::size_t j = bb; j < ee; ++j) ++seen[i * 64 + j];
      });
  });
  for (const std::atomic<int>& s : seen) EXPECT_EQ(s.load(), 1);
}

TEST(ThreadTeam, TeamsOnTwoThreadsAtOnceBothFinish) {
  std::atomic<long> sums[2] = {0, 0};
  auto loop = [&](int k) {
    for (int r = 0; r < 200; ++r)
      parallel_for(1000, 10, 3, [&](std::size_t b, std::size_t e, std::uint32_t) {
        long s = 0;
        for (std::size_t i = b; i < e; ++i) s += long(i);
        sums[k] += s;
      });
  };
  std::thread other(loop, 1);
  loop(0);
  other.join();
  EXPECT_EQ(sums[0].load(), 200L * 999 * 1000 / 2);
  EXPECT_EQ(sums[1].load(), 200L * 999 * 1000 / 2);
}

TEST(ThreadTeam, AnExceptionReachesTheCallerAndTheTeamWorksAfterIt) {
  ThreadTeam team(3);
  EXPECT_THROW(team.run([](std::uint32_t t) {
    if (t == 2) throw std::domain_error("from worker 2");
  }),
               std::domain_error);
  std::atomic<int> calls{0};
  team.run([&](std::uint32_t) { ++calls; });
  EXPECT_EQ(calls.load(), 3);
}

}  // namespace
}  // namespace subcull
