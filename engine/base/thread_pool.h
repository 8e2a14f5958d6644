// A fixed pool of worker threads for intra-op parallelism (one pool per engine instance;
// no global pool). The calling thread takes part in every ParallelFor, so a pool of
// n_threads has n_threads - 1 workers and ThreadPool(1) runs everything inline.
//
//   ThreadPool pool(4);
//   pool.ParallelFor(n_rows, [&](int64_t row) { ... });                 // one index a call
//   pool.ParallelForRange(n, [&](int64_t begin, int64_t end, int worker) {...});
//
// Work is split statically into n_threads contiguous ranges (range w goes to worker w,
// the caller runs range 0), so results never depend on scheduling. `worker` is in
// [0, n_threads()) and can index per-thread scratch.
//
// Thread-safety: ParallelFor* must be called by one thread at a time (the owner of the
// engine instance); nested calls from inside a task run inline on the calling worker.
// Tasks must not throw.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/functional/function_ref.h"

namespace potamoi::engine {

class ThreadPool {
 public:
  // n_threads >= 1 (values below 1 are treated as 1). Never throws: when the system refuses
  // a thread, the pool has fewer (n_threads() says how many).
  explicit ThreadPool(int n_threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int n_threads() const { return n_threads_; }

  // fn(begin, end, worker) over a static partition of [0, n) into at most n_threads()
  // non-empty ranges. Returns when all ranges are done.
  void ParallelForRange(int64_t n, absl::FunctionRef<void(int64_t, int64_t, int)> fn);

  // fn(i) for every i in [0, n).
  void ParallelFor(int64_t n, absl::FunctionRef<void(int64_t)> fn);

 private:
  void WorkerLoop(int worker);

  int n_threads_;  // set once, in the constructor
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;
  // The current job: valid while generation_ is odd-stepped and pending_ > 0.
  const absl::FunctionRef<void(int64_t, int64_t, int)>* job_ ABSL_GUARDED_BY(mu_) = nullptr;
  int64_t job_n_ ABSL_GUARDED_BY(mu_) = 0;
  int job_parts_ ABSL_GUARDED_BY(mu_) = 0;
  uint64_t generation_ ABSL_GUARDED_BY(mu_) = 0;
  int pending_ ABSL_GUARDED_BY(mu_) = 0;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::atomic<bool> busy_{false};  // true while a ParallelFor is running (nesting guard)
};

// Runs fn on `pool` if it is non-null, inline otherwise.
void ParallelForRange(ThreadPool* pool, int64_t n,
                      absl::FunctionRef<void(int64_t, int64_t, int)> fn);
void ParallelFor(ThreadPool* pool, int64_t n, absl::FunctionRef<void(int64_t)> fn);
inline int NumThreads(const ThreadPool* pool) { return pool ? pool->n_threads() : 1; }

}  // namespace potamoi::engine
