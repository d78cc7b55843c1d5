// thread_team.cpp: the workers, their lease, and how they wait.
#include "common/thread_team.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "common/parallel.h"

namespace subcull {

namespace {

// How long an idle worker, or a caller waiting for its workers, polls before it sleeps:
// longer than the gaps between a build's phases, short enough to cost nothing once the
// work is done.
constexpr auto kPollFor = std::chrono::milliseconds(5);

// The job's state in one word, so that a worker reads its generation and its thread
// count together: generation << kCountBits | thread count.
constexpr int kCountBits = 16;
constexpr std::uint64_t kCountMask = (std::uint64_t{1} << kCountBits) - 1;
constexpr std::uint32_t kMaxTeam = std::uint32_t(kCountMask);

// True as soon as done() is; false when it is still false after kPollFor.
template <typename Done>
bool poll(Done&& done) {
  const auto give_up = std::chrono::steady_clock::now() + kPollFor;
  for (std::uint32_t i = 0;; ++i) {
    if (done()) return true;
    if (i % 64 == 63 && std::chrono::steady_clock::now() > give_up) return false;
    std::this_thread::yield();  // lets another thread of this CPU run
  }
}

}  // namespace

// Threads 1..count() that run one job at a time for a caller that is thread 0.
class Workers {
 public:
  Workers() = default;
  ~Workers() {
    {
      std::lock_guard lock(mutex_);
      stop_.store(true, std::memory_order_release);
    }
    wake_.notify_all();
    threads_.join();
  }
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  // Starts workers until there are `count`, fewer when the system gives no more
  // threads, and returns how many there are. Only between jobs.
  std::uint32_t grow(std::uint32_t count) {
    while (threads_.size() < count) {
      const auto t = std::uint32_t(threads_.size() + 1);
      const std::uint64_t seen = state_.load(std::memory_order_relaxed);
      if (!threads_.start([this, t, seen] { work(t, seen); })) break;
    }
    return std::uint32_t(threads_.size());
  }

  // job(t) for every t < n, where n - 1 <= count(); job(0) on this thread.
  void run(std::uint32_t n, const std::function<void(std::uint32_t)>& job) {
    FirstError error;
    // Workers read these only in a job they take part in, and the last job's
    // participants have all returned (pending_ was 0).
    job_ = &job;
    error_ = &error;
    pending_.store(n - 1, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex_);
      const std::uint64_t generation = (state_.load(std::memory_order_relaxed) >> kCountBits) + 1;
      state_.store(generation << kCountBits | n, std::memory_order_release);
    }
    wake_.notify_all();
    error.run([&] { job(0); });
    auto all_done = [this] { return pending_.load(std::memory_order_acquire) == 0; };
    if (!poll(all_done)) {
      std::unique_lock lock(mutex_);
      done_.wait(lock, all_done);
    }
    error.rethrow();
  }

 private:
  void work(std::uint32_t t, std::uint64_t seen) {
    for (;;) {
      auto changed = [&] {
        return stop_.load(std::memory_order_acquire) || state_.load(std::memory_order_acquire) != seen;
      };
      if (!poll(changed)) {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, changed);
      }
      if (stop_.load(std::memory_order_acquire)) return;
      // A worker outside a job may miss it and see the next one: it reads job_ only in
      // a job it takes part in, which cannot end before it does.
      seen = state_.load(std::memory_order_acquire);
      if (t >= (seen & kCountMask)) continue;
      error_->run([&] { (*job_)(t); });
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard lock(mutex_);  // the caller checks pending_ under it before it sleeps
        done_.notify_one();
      }
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::atomic<std::uint64_t> state_{0};
  std::atomic<std::uint32_t> pending_{0};
  std::atomic<bool> stop_{false};
  const std::function<void(std::uint32_t)>* job_ = nullptr;
  FirstError* error_ = nullptr;
  ThreadGroup threads_;  // last: joined before the members above are destroyed
};

namespace {

Workers& shared_workers() {
  static Workers workers;
  return workers;
}
std::atomic<bool> shared_leased{false};

}  // namespace

ThreadTeam::ThreadTeam(std::uint32_t size) {
  size = std::clamp(size, 1u, kMaxTeam);
  if (size == 1) return;
  if (!shared_leased.exchange(true, std::memory_order_acquire)) {
    workers_ = &shared_workers();
  } else {
    own_ = std::make_unique<Workers>();
    workers_ = own_.get();
  }
  size_ = std::min(size, workers_->grow(size - 1) + 1);
}

ThreadTeam::~ThreadTeam() {
  if (workers_ != nullptr && !own_) shared_leased.store(false, std::memory_order_release);
}

void ThreadTeam::run(const std::function<void(std::uint32_t)>& job) {
  if (size_ == 1) {
    job(0);
    return;
  }
  workers_->run(size_, job);
}

}  // namespace subcull
