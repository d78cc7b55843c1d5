// thread_team.h: the process's worker threads, started once and shared by every
// parallel loop (parallel_for, the BVH build's team).
//
// On the virtual machines this project runs on, a new thread often begins 1-3 ms late
// when the process has been idle for a few milliseconds, and a sleeping one wakes in
// about 0.1 ms (docs/experiments.md, "Session 22"); a phase of the masks' build takes
// about 1 ms. So the workers are started once, and after each job they poll for the
// next one for a few milliseconds before they sleep: the phases of a build, which
// follow each other within microseconds, find them awake.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>

namespace subcull {

class Workers;  // thread_team.cpp

// A team of threads for one caller. run(job) calls job(t) for every t < size(), t = 0
// on the calling thread, and returns when all of them have returned; the first
// exception of any job(t) is rethrown then. The team leases the shared workers for its
// lifetime; while another team holds them (a parallel loop inside one, or on another
// thread) it starts threads of its own, as many as it needs. size() is less than asked
// when the system gives no more threads.
class ThreadTeam {
 public:
  explicit ThreadTeam(std::uint32_t size);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  std::uint32_t size() const { return size_; }
  void run(const std::function<void(std::uint32_t)>& job);
  // Whether this team runs on the shared workers (for the tests).
  bool shared() const { return workers_ != nullptr && own_ == nullptr; }

 private:
  Workers* workers_ = nullptr;    // the shared workers, or own_
  std::unique_ptr<Workers> own_;  // set when the shared ones were leased already
  std::uint32_t size_ = 1;
};

}  // namespace subcull
