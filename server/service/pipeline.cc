#include "server/service/pipeline.h"

#include <exception>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

double Ms(absl::Duration d) { return absl::ToDoubleMilliseconds(d); }
double Seconds(double ms) { return ms * 1e-3; }

// Runs a caller's callback. One that throws is logged, not propagated: the thread goes on
// to serve the batch's other jobs, and the callback's own job has no second answer to give.
template <typename Callback>
void CallGuarded(const char* what, uint64_t job_id, Callback&& callback) noexcept {
  try {
    callback();
  } catch (const std::exception& e) {
    spdlog::error("job {}: {} threw: {}", job_id, what, e.what());
  } catch (...) {
    spdlog::error("job {}: {} threw a non-standard exception", job_id, what);
  }
}

}  // namespace

PipelineOptions PipelineOptionsFrom(const ServerConfig& c) {
  PipelineOptions o;
  o.policy.max_batch_size = c.max_batch_size;
  o.policy.max_queue_delay = absl::Microseconds(c.max_queue_delay_us);
  o.policy.max_queue_size = static_cast<size_t>(c.max_queue_size);
  o.policy.stream_priority_boost = absl::Milliseconds(c.stream_priority_boost_ms);
  o.prep_threads = c.prep_threads;
  o.prep_queue_size = static_cast<size_t>(c.prep_queue_size);
  return o;
}

void RecordPowerSample(metrics::Metrics& metrics, const power::PowerSample& sample) {
  metrics.SetPowerWatts(power::Name(sample.source), sample.watts);
  metrics.EnergyJoules(power::Name(sample.source)).Increment(sample.joules_delta);
}

// ---------------------------------------------------------------------------------------
// JobControl

void JobControl::Cancel(const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    if (cancelled_.load(std::memory_order_relaxed)) return;
    status_ = status;
    cancelled_.store(true, std::memory_order_release);
  }
  // Set the flag first: a worker that enqueues after this point sees it and cancels
  // its own request, so one of the two Cancel calls finds it queued.
  if (batcher_ != nullptr) batcher_->Cancel(id_, status);
  // Still waiting for preprocessing: run its task here, where it sees the flag and ends
  // the job at once, rather than leave it holding a place in the bounded queue.
  if (prep_pool_ != nullptr) {
    if (std::function<void()> task = prep_pool_->Take(id_)) task();
  }
}

absl::Status JobControl::cancel_status() const {
  absl::MutexLock lock(&mu_);
  return status_;
}

void JobControl::SetHookRunning(bool running) {
  absl::MutexLock lock(&mu_);
  hook_running_ = running;
}

void JobControl::AwaitHook() const {
  absl::MutexLock lock(&mu_);
  mu_.Await(absl::Condition(
      +[](const bool* running) { return !*running; }, &hook_running_));
}

// ---------------------------------------------------------------------------------------
// A job on its way through the pipeline: first owned by a preprocessing task, then by the
// batcher, then by a batch.

class InferencePipeline::Job final : public batcher::Request {
 public:
  Job(uint64_t id, JobSpec spec, std::shared_ptr<JobControl> control)
      : Request(id, spec.priority, spec.deadline),
        spec(std::move(spec)),
        control(std::move(control)) {}

  void Reject(const absl::Status& status) override { Finish(status); }

  void Finish(absl::StatusOr<JobResult> result) {
    if (finished_) return;
    finished_ = true;
    control->AwaitHook();
    CallGuarded("answering", id(), [&] { spec.done(std::move(result)); });
  }

  JobSpec spec;
  std::shared_ptr<JobControl> control;
  engine::PreparedSample sample;
  absl::Time submitted;
  absl::Duration prep_wait;  // submitted until a preprocessing worker took it
  absl::Time enqueued;
  double preprocess_ms = 0;

 private:
  bool finished_ = false;  // a job is only ever touched by its current owner
};

class InferencePipeline::InstanceExecutor final : public batcher::Executor {
 public:
  explicit InstanceExecutor(InferencePipeline* p) : p_(p) {}
  void Execute(batcher::Batch batch) override {
    auto& box = *p_->mailboxes_[batch.instance];
    absl::MutexLock lock(&box.mu);
    box.batches.push_back(std::move(batch));
  }

 private:
  InferencePipeline* p_;
};

// ---------------------------------------------------------------------------------------

absl::StatusOr<std::unique_ptr<InferencePipeline>> InferencePipeline::Create(
    InferenceBackend* backend, const PipelineOptions& options, metrics::Metrics* metrics,
    power::PowerMonitor* power, const batcher::Clock* clock) {
  if (backend == nullptr || metrics == nullptr || clock == nullptr) {
    return absl::InvalidArgumentError("pipeline: backend, metrics and clock are required");
  }
  PipelineOptions opts = options;
  opts.policy.n_instances = backend->instances();
  if (opts.policy.max_batch_size > backend->max_batch_size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("max batch size %d exceeds what the engine instances were built for (%d)",
                        opts.policy.max_batch_size, backend->max_batch_size()));
  }
  if (opts.prep_threads < 1 || opts.prep_queue_size < 1) {
    return absl::InvalidArgumentError("pipeline: prep_threads and prep_queue_size must be >= 1");
  }
  if (absl::Status s = opts.policy.Validate(); !s.ok()) return s;
  std::unique_ptr<InferencePipeline> p(new InferencePipeline(backend, opts, metrics, power, clock));
  for (int i = 0; i < opts.policy.n_instances; ++i) {
    p->mailboxes_.push_back(std::make_unique<Mailbox>());
  }
  p->executor_ = std::make_unique<InstanceExecutor>(p.get());
  auto batcher = batcher::DynamicBatcher::Create({.policy = opts.policy,
                                                  .clock = clock,
                                                  .executor = p->executor_.get(),
                                                  .start_thread = true});
  if (!batcher.ok()) return batcher.status();
  p->batcher_ = std::move(*batcher);
  for (int i = 0; i < opts.policy.n_instances; ++i) {
    p->instance_threads_.emplace_back([raw = p.get(), i] { raw->InstanceThread(i); });
  }
  p->prep_pool_ = std::make_unique<WorkerPool>(opts.prep_threads, opts.prep_queue_size);
  p->last_cache_ = backend->prompt_cache_stats();
  p->sampler_ = metrics->AddSampler([raw = p.get()] { raw->Sample(); });
  return p;
}

InferencePipeline::InferencePipeline(InferenceBackend* backend, const PipelineOptions& options,
                                     metrics::Metrics* metrics, power::PowerMonitor* power,
                                     const batcher::Clock* clock)
    : backend_(backend), options_(options), metrics_(metrics), power_(power), clock_(clock) {}

InferencePipeline::~InferencePipeline() {
  Stop();
  metrics_->RemoveSampler(sampler_);
}

std::shared_ptr<JobControl> InferencePipeline::Submit(JobSpec spec) {
  auto control = std::make_shared<JobControl>(next_id_.fetch_add(1));
  control->batcher_ = batcher_.get();
  control->prep_pool_ = prep_pool_.get();
  auto job = std::make_unique<Job>(control->id(), std::move(spec), control);
  job->submitted = clock_->Now();
  if (!accepting_.load()) {
    job->Finish(absl::UnavailableError("server is shutting down"));
    return control;
  }
  // The task owns the job through a shared_ptr: std::function must be copyable.
  auto holder = std::make_shared<std::unique_ptr<Job>>(std::move(job));
  preparing_.fetch_add(1);
  if (!prep_pool_->TrySubmit([this, holder] { PrepareAndEnqueue(std::move(*holder)); },
                             control->id())) {
    preparing_.fetch_sub(1);
    // The pool also refuses once Stop() has stopped it.
    (*holder)->Finish(!accepting_.load()
                          ? absl::UnavailableError("server is shutting down")
                          : absl::ResourceExhaustedError(absl::StrFormat(
                                "preprocessing queue is full (%d requests waiting); retry later",
                                options_.prep_queue_size)));
  }
  return control;
}

void InferencePipeline::PrepareAndEnqueue(std::unique_ptr<Job> job) {
  struct Done {
    std::atomic<int64_t>* n;
    ~Done() { n->fetch_sub(1); }
  } done{&preparing_};
  if (job->control->cancelled()) return job->Finish(job->control->cancel_status());
  const absl::Time start = clock_->Now();
  job->prep_wait = start - job->submitted;
  if (start >= job->deadline()) {
    return job->Finish(absl::DeadlineExceededError(absl::StrFormat(
        "deadline exceeded after %.1f ms waiting for preprocessing", Ms(start - job->submitted))));
  }
  absl::StatusOr<engine::PreparedSample> sample;
  try {
    sample = job->spec.prepare();
  } catch (const std::exception& e) {
    sample = absl::InternalError(absl::StrCat("preprocessing threw: ", e.what()));
  } catch (...) {
    sample = absl::InternalError("preprocessing threw a non-standard exception");
  }
  if (!sample.ok()) return job->Finish(sample.status());
  job->sample = std::move(*sample);
  job->enqueued = clock_->Now();
  job->preprocess_ms = Ms(job->enqueued - start);
  metrics_->preprocess_duration().Observe(Seconds(job->preprocess_ms));

  const uint64_t id = job->id();
  std::shared_ptr<JobControl> control = job->control;
  // A copy: once queued, the job (and its spec) may be answered and gone at any moment.
  const std::function<void()> on_enqueued = job->spec.on_enqueued;
  if (on_enqueued) control->SetHookRunning(true);
  std::unique_ptr<batcher::Request> request = std::move(job);
  if (absl::Status s = batcher_->Enqueue(request); !s.ok()) {
    control->SetHookRunning(false);
    static_cast<Job*>(request.get())->Finish(s);
    return;
  }
  if (on_enqueued) {
    CallGuarded("on_enqueued", id, on_enqueued);
    control->SetHookRunning(false);
  }
  if (control->cancelled()) batcher_->Cancel(id, control->cancel_status());
}

void InferencePipeline::InstanceThread(int instance) {
  Mailbox& box = *mailboxes_[instance];
  auto ready = [&box]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(box.mu) {
    return box.stop || !box.batches.empty();
  };
  while (true) {
    std::vector<batcher::Batch> work;
    {
      absl::MutexLock lock(&box.mu);
      box.mu.Await(absl::Condition(&ready));
      if (box.batches.empty()) return;  // stopping and drained
      work.swap(box.batches);
    }
    for (batcher::Batch& b : work) RunBatch(std::move(b));
  }
}

void InferencePipeline::RunBatch(batcher::Batch batch) {
  const absl::Time start = clock_->Now();
  std::vector<Job*> jobs;
  std::vector<engine::PreparedSample> samples;
  std::vector<engine::RunOptions> run_options;
  jobs.reserve(batch.requests.size());
  samples.reserve(batch.requests.size());
  run_options.reserve(batch.requests.size());
  for (auto& r : batch.requests) {
    Job* job = static_cast<Job*>(r.get());
    // The batch may have waited here while this thread answered the previous one: a job
    // cancelled or past its deadline since then ends now instead of running for nobody.
    if (job->control->cancelled()) {
      job->Finish(job->control->cancel_status());
      continue;
    }
    if (job->deadline() <= start) {
      job->Finish(absl::DeadlineExceededError(
          absl::StrFormat("deadline exceeded after %.1f ms, before its batch started",
                          Ms(job->deadline() - job->arrival()))));
      continue;
    }
    if (job->spec.on_start) CallGuarded("on_start", job->id(), job->spec.on_start);
    jobs.push_back(job);
    samples.push_back(std::move(job->sample));
    run_options.push_back(job->spec.run_options);
  }
  const int n = static_cast<int>(jobs.size());
  if (n == 0) {
    batcher_->OnBatchDone(batch.instance, absl::InfiniteDuration());
    return;
  }
  // The engine's time alone: the answers and hooks above are not the batch's cost.
  const absl::Time run_start = clock_->Now();
  power::PowerMonitor::BatchToken token;
  if (power_ != nullptr) token = power_->BeginBatch();
  absl::StatusOr<std::vector<engine::GroundOutput>> outputs;
  try {
    outputs = backend_->Run(batch.instance, samples, run_options);
  } catch (const std::exception& e) {
    outputs = absl::InternalError(absl::StrCat("engine threw: ", e.what()));
  } catch (...) {
    outputs = absl::InternalError("engine threw a non-standard exception");
  }
  const absl::Time end = clock_->Now();
  const double joules = power_ != nullptr ? power_->EndBatch(token) : 0.0;
  batcher_->OnBatchDone(batch.instance, end - run_start, n);

  metrics_->batch_size().Observe(n);
  switch (batch.reason) {
    case batcher::CloseReason::kFull:
      metrics_->batches_closed_full().Increment();
      break;
    case batcher::CloseReason::kDelay:
      metrics_->batches_closed_delay().Increment();
      break;
    case batcher::CloseReason::kDeadline:
      metrics_->batches_closed_deadline().Increment();
      break;
  }
  if (outputs.ok() && static_cast<int>(outputs->size()) != n) {
    outputs = absl::InternalError(
        absl::StrFormat("engine returned %d outputs for a batch of %d", outputs->size(), n));
  }
  // Waiting and execution are measured for failed batches too: they took the time.
  const auto queue_ms = [&](const Job* job) {
    return Ms(job->prep_wait + (start - job->enqueued));
  };
  if (!outputs.ok()) {
    spdlog::error("batch of {} on instance {} failed: {}", n, batch.instance,
                  outputs.status().ToString());
    metrics_->inference_duration().Observe(Seconds(Ms(end - run_start)));
    for (Job* job : jobs) {
      metrics_->queue_duration().Observe(Seconds(queue_ms(job)));
      job->Finish(outputs.status());
    }
    return;
  }
  // The engine's own split when it reports one; else the whole batch counts as inference.
  const double wall_ms = Ms(end - run_start);
  double inference_ms = (*outputs)[0].inference_ms > 0 ? (*outputs)[0].inference_ms : wall_ms;
  metrics_->inference_duration().Observe(Seconds(inference_ms));
  for (int i = 0; i < n; ++i) {
    Job* job = jobs[i];
    JobResult result;
    result.output = std::move((*outputs)[i]);
    result.queue_ms = queue_ms(job);
    result.preprocess_ms = job->preprocess_ms;
    result.inference_ms = inference_ms;
    result.postprocess_ms = result.output.postprocess_ms;
    result.batch_size = n;
    result.energy_joules = joules / n;
    metrics_->queue_duration().Observe(Seconds(result.queue_ms));
    metrics_->postprocess_duration().Observe(Seconds(result.postprocess_ms));
    if (power_ != nullptr) metrics_->inference_energy().Observe(result.energy_joules);
    if (result.output.radar_check_lowered > 0)
      metrics_->radar_check_lowered().Increment(result.output.radar_check_lowered);
    if (result.output.position_check_lowered > 0)
      metrics_->position_check_lowered().Increment(result.output.position_check_lowered);
    if (result.output.color_check_lowered > 0)
      metrics_->color_check_lowered().Increment(result.output.color_check_lowered);
    if (result.output.count_check_lowered > 0)
      metrics_->count_check_lowered().Increment(result.output.count_check_lowered);
    job->Finish(std::move(result));
  }
}

void InferencePipeline::Stop() {
  {
    absl::MutexLock lock(&stop_mu_);
    if (stopped_) return;
    stopped_ = true;
  }
  accepting_.store(false);
  prep_pool_->Stop();  // runs what is queued; those jobs enqueue or fail
  batcher_->Stop();    // rejects what is still queued
  for (auto& box : mailboxes_) {
    absl::MutexLock lock(&box->mu);
    box->stop = true;
  }
  for (auto& t : instance_threads_) t.join();
}

size_t InferencePipeline::InFlightCount() const {
  return batcher_->InFlightCount() + static_cast<size_t>(preparing_.load());
}

size_t InferencePipeline::BatchQueueDepth() const { return batcher_->queue_depth(); }

size_t InferencePipeline::PrepareQueueDepth() const { return prep_pool_->queue_depth(); }

void InferencePipeline::Sample() {
  metrics_->queue_depth_preprocess().Set(static_cast<double>(prep_pool_->queue_depth()));
  metrics_->queue_depth_batch().Set(static_cast<double>(batcher_->queue_depth()));
  metrics_->batch_latency_estimate().Set(absl::ToDoubleSeconds(batcher_->latency_estimate()));
  const engine::PromptCacheStats now = backend_->prompt_cache_stats();
  if (now.hits >= last_cache_.hits) {
    metrics_->prompt_cache_hits().Increment(static_cast<double>(now.hits - last_cache_.hits));
  }
  if (now.misses >= last_cache_.misses) {
    metrics_->prompt_cache_misses().Increment(static_cast<double>(now.misses - last_cache_.misses));
  }
  last_cache_ = now;
}

}  // namespace potamoi::server
