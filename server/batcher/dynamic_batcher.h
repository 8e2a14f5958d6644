// Dynamic batcher, after Triton core's DynamicBatchScheduler: requests are queued by
// priority class, a single batcher thread closes batches and hands them to an executor
// that runs them on one of `n_instances` engine instances.
//
//   FakeClock clock;                      // or MonotonicClock
//   MyExecutor executor;                  // implements Executor
//   auto batcher = DynamicBatcher::Create({.policy = policy, .clock = &clock,
//                                          .executor = &executor});
//   std::unique_ptr<Request> r = std::make_unique<MyRequest>(...);
//   absl::Status s = (*batcher)->Enqueue(r);   // OK: the batcher owns it, r is null
//   ...                                        // executor->Execute(batch) happens
//   (*batcher)->OnBatchDone(batch.instance, measured_execution_time);
//
// A batch is formed only when an instance is free. It closes, in this order of checks:
//   full      the queue holds max_batch_size requests;
//   delay     the oldest queued request arrived max_queue_delay ago or more;
//   deadline  some queued request would miss its deadline if it waited any longer,
//             judged by the latency estimate (BatchLatencyModel: a moving average of
//             measured execution times per batch size).
// Requests whose deadline passes while queued are rejected with DeadlineExceeded.
//
// Determinism for tests (cf. Triton's TRITONSERVER_DELAY_SCHEDULER, here an explicit
// option instead of an environment variable): with start_thread = false no thread is
// started; the test advances a FakeClock and calls Pump(), which runs exactly one
// scheduling pass on the calling thread.
//
// Thread-safety: every public method may be called from any thread. Executor::Execute
// and Request::Reject are always called without the batcher's lock held, so they may
// call back into the batcher (Enqueue, Cancel, OnBatchDone).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "server/batcher/batch_policy.h"
#include "server/batcher/clock.h"
#include "server/batcher/latency_model.h"
#include "server/batcher/request.h"
#include "server/batcher/request_queue.h"

namespace potamoi::server::batcher {

class Executor {
 public:
  virtual ~Executor() = default;
  // Takes ownership of the batch. The executor must later call
  // DynamicBatcher::OnBatchDone(batch.instance, execution_time) exactly once, from any
  // thread (inline from Execute too); until then that instance gets no other batch.
  virtual void Execute(Batch batch) = 0;
};

struct BatcherOptions {
  BatchPolicy policy;
  const Clock* clock = nullptr;  // required; must outlive the batcher
  Executor* executor = nullptr;  // required; must outlive the batcher
  // False: no batcher thread; the owner drives scheduling with Pump() (tests).
  bool start_thread = true;
};

class DynamicBatcher {
 public:
  // InvalidArgument for a bad policy or a missing clock/executor.
  static absl::StatusOr<std::unique_ptr<DynamicBatcher>> Create(const BatcherOptions& options);
  ~DynamicBatcher();  // Stop()s
  DynamicBatcher(const DynamicBatcher&) = delete;
  DynamicBatcher& operator=(const DynamicBatcher&) = delete;

  // On OK the batcher owns the request and `request` is null. On error the caller keeps
  // it (Reject is NOT called) and the status says why:
  //   Unavailable        the batcher is stopped
  //   ResourceExhausted  max_queue_size requests are already waiting
  //   DeadlineExceeded   the deadline has passed, or the request cannot finish before it
  //                      given the running batches, the queue ahead and the latency
  //                      estimate (shed at once). A request that finds the queue empty
  //                      and an instance free is never shed: it runs at once, and its
  //                      batch corrects an estimate that had grown too long.
  absl::Status Enqueue(std::unique_ptr<Request>& request);

  // If the request is still queued, removes it, calls its Reject(status) on this thread
  // and returns true. False when it is not queued (already batched, rejected or unknown).
  bool Cancel(uint64_t id, const absl::Status& status);

  // The executor's report that `instance` finished its batch after `execution_time`
  // (feeds the latency estimate; absl::InfiniteDuration(): the batch did not run, as when
  // all its requests ended before it started, and the estimate stays). `executed`: how many
  // of its requests ran (-1: all; the executor drops those that ended while it waited),
  // the size the time is learnt for. Wakes the batcher thread.
  void OnBatchDone(int instance, absl::Duration execution_time, int executed = -1);

  // Rejects every queued request with Unavailable, joins the batcher thread; later
  // Enqueues fail with Unavailable. Batches already handed out are not waited for.
  // Idempotent.
  void Stop();

  struct PumpResult {
    int batches = 0;                        // batches handed to the executor
    int rejected = 0;                       // requests rejected (deadline expired)
    std::optional<absl::Time> next_wakeup;  // when a further pass could do something
  };
  // Manual mode: one scheduling pass at clock->Now() on the calling thread. Also usable
  // (though pointless) with a thread running.
  PumpResult Pump();

  size_t queue_depth() const;
  // Queued plus executing requests.
  size_t InFlightCount() const;
  int busy_instances() const;
  // The expected execution time of a batch of `batch_size` (default: a full one).
  absl::Duration latency_estimate(int batch_size = 0) const;
  const BatchPolicy& policy() const { return policy_; }

 private:
  explicit DynamicBatcher(const BatcherOptions& options);

  struct Pass {
    std::vector<Batch> batches;
    std::vector<std::unique_ptr<Request>> expired;
    std::optional<absl::Time> next_wakeup;
  };
  // Expires, closes and forms batches at `now`. 'mu_' must be held.
  Pass RunPassLocked(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Whether the queue should be closed into a batch now. 'mu_' must be held.
  std::optional<CloseReason> CloseReasonLocked(absl::Time now) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // When a pass could next change something. 'mu_' must be held.
  std::optional<absl::Time> NextWakeupLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // How long a request with `ahead` requests queued before it would take to finish: the
  // wait for an instance (the soonest running batch's expected rest), the full rounds
  // ahead, then its own batch. Zero when no latency is known. 'mu_' must be held.
  absl::Duration NeededLocked(size_t ahead, absl::Time now) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The lowest free instance, or -1. 'mu_' must be held.
  int FreeInstanceLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Hands out batches and rejects expired requests; 'mu_' must NOT be held.
  void Deliver(Pass& pass) ABSL_LOCKS_EXCLUDED(mu_);
  void BatcherThread();

  const BatchPolicy policy_;
  const Clock* const clock_;
  Executor* const executor_;

  // std::mutex rather than absl::Mutex: ThreadSanitizer understands it even though
  // Debian's Abseil is not built with TSan annotations (see -DPOTAMOI_TSAN=ON).
  mutable std::mutex mu_;
  std::condition_variable cv_;
  RequestQueue queue_ ABSL_GUARDED_BY(mu_);
  std::vector<size_t> executing_ ABSL_GUARDED_BY(mu_);  // per instance; 0 = free
  std::vector<bool> busy_ ABSL_GUARDED_BY(mu_);
  std::vector<absl::Time> started_ ABSL_GUARDED_BY(mu_);  // per instance, while busy
  BatchLatencyModel latency_ ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  bool wake_ ABSL_GUARDED_BY(mu_) = false;  // state changed since the thread last looked
  std::thread thread_;
};

}  // namespace potamoi::server::batcher
