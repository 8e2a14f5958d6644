#include "engine/base/thread_pool.h"

#include <algorithm>
#include <exception>

namespace potamoi::engine {
namespace {

// Range `part` of a split of [0, n) into `parts` near-equal contiguous pieces.
inline void PartBounds(int64_t n, int parts, int part, int64_t* begin, int64_t* end) {
  const int64_t base = n / parts, rem = n % parts;
  *begin = part * base + std::min<int64_t>(part, rem);
  *end = *begin + base + (part < rem ? 1 : 0);
}

}  // namespace

ThreadPool::ThreadPool(int n_threads) : n_threads_(std::max(1, n_threads)) {
  try {
    workers_.reserve(n_threads_ - 1);
    for (int w = 1; w < n_threads_; ++w) workers_.emplace_back([this, w] { WorkerLoop(w); });
  } catch (const std::exception&) {
    // The system refused a thread (a pids limit, memory): run on the ones that started;
    // n_threads() tells the owner.
    n_threads_ = static_cast<int>(workers_.size()) + 1;
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::WorkerLoop(int worker) {
  uint64_t seen = 0;
  for (;;) {
    const absl::FunctionRef<void(int64_t, int64_t, int)>* job;
    int64_t n;
    int parts;
    {
      std::unique_lock<std::mutex> lock(mu_);
      work_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      job = job_;
      n = job_n_;
      parts = job_parts_;
    }
    if (worker < parts) {
      int64_t begin, end;
      PartBounds(n, parts, worker, &begin, &end);
      (*job)(begin, end, worker);
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::ParallelForRange(int64_t n, absl::FunctionRef<void(int64_t, int64_t, int)> fn) {
  if (n <= 0) return;
  const int parts = static_cast<int>(std::min<int64_t>(n, n_threads_));
  // Inline when there is nothing to share or when called from inside a task.
  bool expected = false;
  if (parts == 1 || !busy_.compare_exchange_strong(expected, true)) {
    fn(0, n, 0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = &fn;
    job_n_ = n;
    job_parts_ = parts;
    pending_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  work_cv_.notify_all();
  int64_t begin, end;
  PartBounds(n, parts, 0, &begin, &end);
  fn(begin, end, 0);
  {
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, [&] { return pending_ == 0; });
    job_ = nullptr;
  }
  busy_.store(false);
}

void ThreadPool::ParallelFor(int64_t n, absl::FunctionRef<void(int64_t)> fn) {
  ParallelForRange(n, [&](int64_t begin, int64_t end, int) {
    for (int64_t i = begin; i < end; ++i) fn(i);
  });
}

void ParallelForRange(ThreadPool* pool, int64_t n,
                      absl::FunctionRef<void(int64_t, int64_t, int)> fn) {
  if (pool) {
    pool->ParallelForRange(n, fn);
  } else if (n > 0) {
    fn(0, n, 0);
  }
}

void ParallelFor(ThreadPool* pool, int64_t n, absl::FunctionRef<void(int64_t)> fn) {
  ParallelForRange(pool, n, [&](int64_t begin, int64_t end, int) {
    for (int64_t i = begin; i < end; ++i) fn(i);
  });
}

}  // namespace potamoi::engine
