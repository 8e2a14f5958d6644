// Fixed-size thread pool with a bounded FIFO, for preprocessing (Engine::Prepare is
// thread-safe and CPU-bound, so it runs beside the batcher instead of on gRPC threads).
//
//   WorkerPool pool(/*threads=*/2, /*max_queued=*/64);
//   if (!pool.TrySubmit([] { ... }, /*key=*/job_id)) { /* full: answer RESOURCE_EXHAUSTED */ }
//   if (auto task = pool.Take(job_id)) task();  // still queued: run it now, here
//
// Thread-safety: all methods are thread-safe. Tasks must not throw (the pool catches and
// logs anything that escapes, so a bug cannot take a worker down).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace potamoi::server {

class WorkerPool {
 public:
  WorkerPool(int threads, size_t max_queued);
  ~WorkerPool();  // Stop()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // False (and `task` dropped unrun) when max_queued tasks are waiting or after Stop.
  // `key` (nonzero) lets Take find the task later.
  bool TrySubmit(std::function<void()> task, uint64_t key = 0);
  // Removes the queued task submitted with `key` and returns it; empty when no worker
  // will run it any more (taken already, or never queued). Lets a cancelled request leave
  // the queue at once instead of holding its place until a worker reaches it.
  std::function<void()> Take(uint64_t key);
  // Refuses new tasks, runs the queued ones, joins the workers. Idempotent.
  void Stop();
  size_t queue_depth() const;

 private:
  void Worker();

  const size_t max_queued_;
  mutable absl::Mutex mu_;
  struct Task {
    uint64_t key;
    std::function<void()> run;
  };
  std::deque<Task> tasks_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace potamoi::server
