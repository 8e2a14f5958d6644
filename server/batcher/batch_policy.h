// The dynamic batcher's knobs, named as Triton's dynamic_batching config names them
// (max batch size, max queue delay, queue policy), plus the two things this server adds:
// a priority class with aging, and a latency estimate used to shed hopeless requests.
#pragma once

#include <cstddef>

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace potamoi::server::batcher {

struct BatchPolicy {
  // A batch closes as soon as it holds this many requests ("full").
  int max_batch_size = 8;
  // ... or when the oldest queued request has waited this long ("delay"), counted from
  // its arrival at the batcher. Zero sends every request as soon as an instance is free.
  absl::Duration max_queue_delay = absl::Microseconds(2000);
  // Requests waiting in the queue, all priority classes together. Enqueue beyond this
  // answers ResourceExhausted.
  size_t max_queue_size = 64;
  // Engine instances: at most this many batches execute at once. A batch is formed only
  // when an instance is free, so under load requests pile up and batches grow.
  int n_instances = 1;
  // Priority with aging: a stream frame is ordered as if it had arrived this much
  // earlier than it did. A bulk request that has waited longer than this goes ahead of
  // newer stream frames, so bulk work is delayed by at most this much, never starved.
  absl::Duration stream_priority_boost = absl::Milliseconds(50);
  // Batch execution time assumed before any batch has been measured. Zero disables
  // deadline-based shedding and "deadline" closes until the first measurement.
  absl::Duration initial_latency_estimate = absl::ZeroDuration();
  // Weight of the newest measurement in the exponentially weighted moving average of
  // batch execution time.
  double latency_ewma_alpha = 0.2;

  // InvalidArgument naming the first bad knob.
  absl::Status Validate() const {
    if (max_batch_size < 1) return absl::InvalidArgumentError("max_batch_size must be >= 1");
    if (max_queue_delay < absl::ZeroDuration())
      return absl::InvalidArgumentError("max_queue_delay must be >= 0");
    if (max_queue_size < 1) return absl::InvalidArgumentError("max_queue_size must be >= 1");
    if (n_instances < 1) return absl::InvalidArgumentError("n_instances must be >= 1");
    if (stream_priority_boost < absl::ZeroDuration())
      return absl::InvalidArgumentError("stream_priority_boost must be >= 0");
    if (initial_latency_estimate < absl::ZeroDuration())
      return absl::InvalidArgumentError("initial_latency_estimate must be >= 0");
    if (!(latency_ewma_alpha > 0 && latency_ewma_alpha <= 1))
      return absl::InvalidArgumentError("latency_ewma_alpha must be in (0, 1]");
    return absl::OkStatus();
  }
};

}  // namespace potamoi::server::batcher
