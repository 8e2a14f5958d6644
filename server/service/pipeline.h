// The request path behind the RPC handlers, independent of gRPC:
//
//   Submit ─▶ WorkerPool (Prepare) ─▶ DynamicBatcher ─▶ instance thread i (Run) ─▶ done
//
// Each job ends in exactly one call of its `done` callback, with a result or a status:
//   ResourceExhausted  the preprocessing or batch queue is full
//   DeadlineExceeded   the deadline passed, or cannot be met (shed by the batcher)
//   Cancelled / other  JobControl::Cancel(status) while it was not yet running
//   InvalidArgument    Prepare refused the input
//   Unavailable        the pipeline is stopping
//   whatever Run returned, for every request of a failed batch
// `done` may run synchronously inside Submit (immediate refusals) or on a worker, batcher
// or instance thread, and never under a pipeline lock: it may call Submit or Cancel.
//
// Thread-safety: all public methods are thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/batcher/dynamic_batcher.h"
#include "server/metrics/metrics.h"
#include "server/power/power_monitor.h"
#include "server/service/backend.h"
#include "server/service/worker_pool.h"

namespace potamoi::server {

struct JobResult {
  engine::GroundOutput output;
  double queue_ms = 0;  // waiting for a preprocessing worker + in the batch queue
  double preprocess_ms = 0;
  double inference_ms = 0;  // the whole batch
  double postprocess_ms = 0;
  int batch_size = 0;
  double energy_joules = 0;  // this request's share of its batch
};

struct JobSpec {
  batcher::Priority priority = batcher::Priority::kBulk;
  absl::Time deadline = absl::InfiniteFuture();
  std::string request_id;  // for logs
  // Runs on a preprocessing worker; what it reads must stay valid until `done`.
  std::function<absl::StatusOr<engine::PreparedSample>()> prepare;
  engine::RunOptions run_options;
  // Optional: called once the job is in the batch queue (prepared and accepted there), on
  // the preprocessing worker, before `done` can be called; not called for a job that ends
  // before that. What a newer job may displace is safe to displace from here on. It must
  // not cancel its own job (its answer waits for the hook).
  std::function<void()> on_enqueued;
  // Optional: called when the job's batch starts (it can no longer be cancelled).
  std::function<void()> on_start;
  std::function<void(absl::StatusOr<JobResult>)> done;  // required; exactly once
  // Neither callback should throw; if one does, the pipeline logs it and goes on serving
  // the other jobs (a `done` that threw is not called again).
};

// The caller's handle on a submitted job.
class JobControl {
 public:
  explicit JobControl(uint64_t id) : id_(id) {}
  // Ends the job with `status` if it has not started running; otherwise no effect (the
  // result arrives as usual). Thread-safe, idempotent (the first status wins).
  void Cancel(const absl::Status& status);
  uint64_t id() const { return id_; }
  bool cancelled() const { return cancelled_.load(std::memory_order_acquire); }
  absl::Status cancel_status() const;

 private:
  friend class InferencePipeline;
  // While the job's on_enqueued runs, its answer waits: a queued job can be batched, run
  // and answered on another thread at once, and `done` must not overtake the hook.
  void SetHookRunning(bool running);
  void AwaitHook() const;

  const uint64_t id_;
  std::atomic<bool> cancelled_{false};
  mutable absl::Mutex mu_;
  absl::Status status_ ABSL_GUARDED_BY(mu_);
  bool hook_running_ ABSL_GUARDED_BY(mu_) = false;
  // Set before the control is handed out.
  batcher::DynamicBatcher* batcher_ = nullptr;
  WorkerPool* prep_pool_ = nullptr;
};

struct PipelineOptions {
  batcher::BatchPolicy policy;  // n_instances is taken from the backend
  int prep_threads = 2;
  size_t prep_queue_size = 64;
};

// The pipeline settings of a daemon configuration.
PipelineOptions PipelineOptionsFrom(const ServerConfig& config);

// Publishes one power sample: potamoi_power_watts and potamoi_energy_joules_total.
void RecordPowerSample(metrics::Metrics& metrics, const power::PowerSample& sample);

class InferencePipeline {
 public:
  // `backend`, `metrics` and `clock` must outlive the pipeline; `power` may be null.
  static absl::StatusOr<std::unique_ptr<InferencePipeline>> Create(InferenceBackend* backend,
                                                                   const PipelineOptions& options,
                                                                   metrics::Metrics* metrics,
                                                                   power::PowerMonitor* power,
                                                                   const batcher::Clock* clock);
  ~InferencePipeline();  // Stop()

  // Never null. `spec.done` is called exactly once (see the file comment).
  std::shared_ptr<JobControl> Submit(JobSpec spec);

  // Refuses new jobs (Unavailable), finishes preprocessing, rejects what is still
  // queued with Unavailable, lets running batches finish, joins every thread.
  void Stop();

  InferenceBackend& backend() { return *backend_; }
  int max_batch_size() const { return options_.policy.max_batch_size; }
  size_t InFlightCount() const;
  // Prepared jobs waiting for an instance (InFlightCount less those preparing or running).
  size_t BatchQueueDepth() const;
  // Jobs waiting for a preprocessing worker (not those being prepared).
  size_t PrepareQueueDepth() const;

 private:
  class Job;
  class InstanceExecutor;
  InferencePipeline(InferenceBackend* backend, const PipelineOptions& options,
                    metrics::Metrics* metrics, power::PowerMonitor* power,
                    const batcher::Clock* clock);
  void PrepareAndEnqueue(std::unique_ptr<Job> job);
  void RunBatch(batcher::Batch batch);
  void InstanceThread(int instance);
  void Sample();

  InferenceBackend* const backend_;
  const PipelineOptions options_;
  metrics::Metrics* const metrics_;
  power::PowerMonitor* const power_;
  const batcher::Clock* const clock_;
  std::unique_ptr<InstanceExecutor> executor_;
  std::unique_ptr<batcher::DynamicBatcher> batcher_;
  std::unique_ptr<WorkerPool> prep_pool_;
  std::atomic<uint64_t> next_id_{1};
  std::atomic<bool> accepting_{true};
  std::atomic<int64_t> preparing_{0};
  int sampler_ = -1;
  engine::PromptCacheStats last_cache_;  // sampler thread only

  // One mailbox per instance; the batcher gives an instance one batch at a time.
  struct Mailbox {
    absl::Mutex mu;
    std::vector<batcher::Batch> batches ABSL_GUARDED_BY(mu);
    bool stop ABSL_GUARDED_BY(mu) = false;
  };
  std::vector<std::unique_ptr<Mailbox>> mailboxes_;
  std::vector<std::thread> instance_threads_;
  absl::Mutex stop_mu_;
  bool stopped_ ABSL_GUARDED_BY(stop_mu_) = false;
};

}  // namespace potamoi::server
