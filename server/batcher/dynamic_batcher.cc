#include "server/batcher/dynamic_batcher.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"

namespace potamoi::server::batcher {
namespace {

double Ms(absl::Duration d) { return absl::ToDoubleMilliseconds(d); }

}  // namespace

absl::StatusOr<std::unique_ptr<DynamicBatcher>> DynamicBatcher::Create(
    const BatcherOptions& options) {
  if (absl::Status s = options.policy.Validate(); !s.ok()) return s;
  if (options.clock == nullptr) return absl::InvalidArgumentError("batcher: clock is required");
  if (options.executor == nullptr)
    return absl::InvalidArgumentError("batcher: executor is required");
  std::unique_ptr<DynamicBatcher> batcher(new DynamicBatcher(options));
  if (options.start_thread)
    batcher->thread_ = std::thread([b = batcher.get()] { b->BatcherThread(); });
  return batcher;
}

DynamicBatcher::DynamicBatcher(const BatcherOptions& options)
    : policy_(options.policy),
      clock_(options.clock),
      executor_(options.executor),
      queue_(options.policy.stream_priority_boost),
      executing_(options.policy.n_instances, 0),
      busy_(options.policy.n_instances, false),
      started_(options.policy.n_instances),
      latency_(options.policy.max_batch_size, options.policy.initial_latency_estimate,
               options.policy.latency_ewma_alpha) {}

DynamicBatcher::~DynamicBatcher() { Stop(); }

absl::Status DynamicBatcher::Enqueue(std::unique_ptr<Request>& request) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    const absl::Time now = clock_->Now();
    if (stopping_) return absl::UnavailableError("batcher is stopped: server is shutting down");
    if (request->deadline() <= now) {
      return absl::DeadlineExceededError("deadline had passed before the request was queued");
    }
    if (queue_.size() >= policy_.max_queue_size) {
      return absl::ResourceExhaustedError(
          absl::StrFormat("batch queue is full (%d requests waiting); retry later", queue_.size()));
    }
    const size_t ahead =
        request->priority() == Priority::kStream ? queue_.size(Priority::kStream) : queue_.size();
    // Shedding is for a backlog: an idle server runs the request, and learns from it.
    if (ahead > 0 || FreeInstanceLocked() < 0) {
      const absl::Duration needed = NeededLocked(ahead, now);
      if (now + needed > request->deadline()) {
        return absl::DeadlineExceededError(absl::StrFormat(
            "cannot finish before its deadline: needs about %.1f ms (%d request(s) queued "
            "ahead, %d of %d instance(s) busy), %.1f ms left",
            Ms(needed), ahead, std::count(busy_.begin(), busy_.end(), true), policy_.n_instances,
            Ms(request->deadline() - now)));
      }
    }
    queue_.Push(std::move(request), now);
    wake_ = true;
  }
  cv_.notify_one();
  return absl::OkStatus();
}

bool DynamicBatcher::Cancel(uint64_t id, const absl::Status& status) {
  std::unique_ptr<Request> removed;
  {
    std::lock_guard<std::mutex> lock(mu_);
    removed = queue_.Remove(id);
    if (removed != nullptr) wake_ = true;
  }
  if (removed == nullptr) return false;
  removed->Reject(status);
  cv_.notify_one();
  return true;
}

void DynamicBatcher::OnBatchDone(int instance, absl::Duration execution_time, int executed) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (instance < 0 || instance >= policy_.n_instances) return;
    // Not run (InfiniteDuration): nothing to learn about the latency.
    if (execution_time != absl::InfiniteDuration()) {
      const size_t size = executed >= 0 ? static_cast<size_t>(executed) : executing_[instance];
      latency_.Observe(static_cast<int>(std::max<size_t>(size, 1)), execution_time);
    }
    busy_[instance] = false;
    executing_[instance] = 0;
    wake_ = true;
  }
  cv_.notify_one();
}

void DynamicBatcher::Stop() {
  std::vector<std::unique_ptr<Request>> remaining;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!stopping_) {
      stopping_ = true;
      remaining = queue_.RemoveIf([](const Request&) { return true; });
    }
    wake_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  for (auto& r : remaining) r->Reject(absl::UnavailableError("server is shutting down"));
}

DynamicBatcher::PumpResult DynamicBatcher::Pump() {
  Pass pass;
  {
    std::lock_guard<std::mutex> lock(mu_);
    pass = RunPassLocked(clock_->Now());
  }
  PumpResult result{static_cast<int>(pass.batches.size()), static_cast<int>(pass.expired.size()),
                    pass.next_wakeup};
  Deliver(pass);
  return result;
}

size_t DynamicBatcher::queue_depth() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

size_t DynamicBatcher::InFlightCount() const {
  std::lock_guard<std::mutex> lock(mu_);
  size_t n = queue_.size();
  for (size_t e : executing_) n += e;
  return n;
}

int DynamicBatcher::busy_instances() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(std::count(busy_.begin(), busy_.end(), true));
}

absl::Duration DynamicBatcher::latency_estimate(int batch_size) const {
  std::lock_guard<std::mutex> lock(mu_);
  return latency_.Estimate(batch_size > 0 ? batch_size : policy_.max_batch_size);
}

absl::Duration DynamicBatcher::NeededLocked(size_t ahead, absl::Time now) const {
  const size_t max_batch = static_cast<size_t>(policy_.max_batch_size);
  const size_t per_round = max_batch * policy_.n_instances;
  // Its own batch holds at least the requests ahead of it in that batch, and itself.
  const absl::Duration own = latency_.Estimate(static_cast<int>(ahead % per_round % max_batch) + 1);
  if (own == absl::ZeroDuration()) return absl::ZeroDuration();
  absl::Duration wait = absl::ZeroDuration();
  if (FreeInstanceLocked() < 0) {
    wait = absl::InfiniteDuration();
    for (int i = 0; i < policy_.n_instances; ++i) {
      const absl::Time done = started_[i] + latency_.Estimate(static_cast<int>(executing_[i]));
      wait = std::min(wait, std::max(done - now, absl::ZeroDuration()));
    }
  }
  const int64_t full_rounds = static_cast<int64_t>(ahead / per_round);
  return wait + latency_.Estimate(policy_.max_batch_size) * full_rounds + own;
}

int DynamicBatcher::FreeInstanceLocked() const {
  for (int i = 0; i < policy_.n_instances; ++i) {
    if (!busy_[i]) return i;
  }
  return -1;
}

std::optional<CloseReason> DynamicBatcher::CloseReasonLocked(absl::Time now) const {
  if (queue_.empty()) return std::nullopt;
  if (queue_.size() >= static_cast<size_t>(policy_.max_batch_size)) return CloseReason::kFull;
  if (now >= *queue_.OldestArrival() + policy_.max_queue_delay) return CloseReason::kDelay;
  const absl::Duration latency = latency_.Estimate(static_cast<int>(queue_.size()));
  bool urgent = false;
  queue_.ForEach([&](const Request& r) {
    if (r.deadline() - latency <= now) urgent = true;
  });
  if (urgent) return CloseReason::kDeadline;
  return std::nullopt;
}

std::optional<absl::Time> DynamicBatcher::NextWakeupLocked() const {
  if (queue_.empty()) return std::nullopt;
  absl::Time earliest_deadline = absl::InfiniteFuture();
  queue_.ForEach(
      [&](const Request& r) { earliest_deadline = std::min(earliest_deadline, r.deadline()); });
  absl::Time wake = earliest_deadline;  // expiry, whether or not an instance is free
  if (FreeInstanceLocked() >= 0) {
    wake = std::min(wake, *queue_.OldestArrival() + policy_.max_queue_delay);
    if (earliest_deadline != absl::InfiniteFuture()) {
      wake = std::min(wake, earliest_deadline - latency_.Estimate(static_cast<int>(queue_.size())));
    }
  }
  if (wake == absl::InfiniteFuture()) return std::nullopt;
  return wake;
}

DynamicBatcher::Pass DynamicBatcher::RunPassLocked(absl::Time now) {
  Pass pass;
  pass.expired = queue_.RemoveIf([now](const Request& r) { return r.deadline() <= now; });
  for (int instance = FreeInstanceLocked(); instance >= 0; instance = FreeInstanceLocked()) {
    std::optional<CloseReason> reason = CloseReasonLocked(now);
    if (!reason) break;
    Batch batch;
    batch.instance = instance;
    batch.reason = *reason;
    batch.closed_at = now;
    while (batch.requests.size() < static_cast<size_t>(policy_.max_batch_size)) {
      std::unique_ptr<Request> r = queue_.PopNext();
      if (r == nullptr) break;
      batch.requests.push_back(std::move(r));
    }
    busy_[instance] = true;
    executing_[instance] = batch.requests.size();
    started_[instance] = now;
    pass.batches.push_back(std::move(batch));
  }
  pass.next_wakeup = NextWakeupLocked();
  return pass;
}

void DynamicBatcher::Deliver(Pass& pass) {
  for (auto& r : pass.expired) {
    r->Reject(absl::DeadlineExceededError(absl::StrFormat(
        "deadline exceeded after %.1f ms in the batch queue", Ms(r->deadline() - r->arrival()))));
  }
  pass.expired.clear();
  for (Batch& batch : pass.batches) executor_->Execute(std::move(batch));
  pass.batches.clear();
}

void DynamicBatcher::BatcherThread() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    wake_ = false;
    Pass pass = RunPassLocked(clock_->Now());
    if (!pass.batches.empty() || !pass.expired.empty()) {
      lock.unlock();
      Deliver(pass);
      lock.lock();
      continue;
    }
    // Sleep until the computed wake-up or until Enqueue/Cancel/OnBatchDone/Stop notify.
    const auto woken = [this]() ABSL_NO_THREAD_SAFETY_ANALYSIS { return wake_ || stopping_; };
    if (pass.next_wakeup) {
      // An interval (waited on the steady clock), not a wall-clock instant; capped, since
      // a far-off wake-up would overflow the wait (a spurious wake only re-runs the pass).
      const absl::Duration wait = std::min(*pass.next_wakeup - clock_->Now(), absl::Hours(1));
      cv_.wait_for(lock, absl::ToChronoNanoseconds(wait), woken);
    } else {
      cv_.wait(lock, woken);
    }
  }
}

}  // namespace potamoi::server::batcher
