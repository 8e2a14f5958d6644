// What the batcher queues: an abstract request with an id, a priority class and a
// deadline. The service derives its own request type (the prepared sample, the run
// options, the completion) and downcasts in its executor; the batcher never looks inside.
//
// Ownership: the batcher owns a request from a successful Enqueue until it either puts it
// into a Batch handed to the executor, or ends it by calling Reject() exactly once (queue
// timeout, cancellation, shutdown) and destroying it. Reject() runs on the batcher's
// thread (or the thread that called Cancel/Stop/Pump), never under the batcher's lock.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace potamoi::server::batcher {

// Stream frames go ahead of bulk unary calls (with aging, see BatchPolicy).
enum class Priority { kStream, kBulk };

// Why a batch was closed; the metrics label is Name(reason).
enum class CloseReason { kFull, kDelay, kDeadline };

inline std::string_view Name(CloseReason reason) {
  switch (reason) {
    case CloseReason::kFull:
      return "full";
    case CloseReason::kDelay:
      return "delay";
    case CloseReason::kDeadline:
      return "deadline";
  }
  return "unknown";
}

class Request {
 public:
  // `id` must be unique among queued requests (Cancel finds requests by id).
  // `deadline` is absl::InfiniteFuture() for none.
  Request(uint64_t id, Priority priority, absl::Time deadline)
      : id_(id), priority_(priority), deadline_(deadline) {}
  virtual ~Request() = default;
  Request(const Request&) = delete;
  Request& operator=(const Request&) = delete;

  // Called at most once, when the batcher gives up on a queued request. The request is
  // destroyed right after.
  virtual void Reject(const absl::Status& status) = 0;

  uint64_t id() const { return id_; }
  Priority priority() const { return priority_; }
  absl::Time deadline() const { return deadline_; }
  // Set by the batcher on Enqueue.
  absl::Time arrival() const { return arrival_; }

 private:
  friend class DynamicBatcher;
  friend class RequestQueue;
  uint64_t id_;
  Priority priority_;
  absl::Time deadline_;
  absl::Time arrival_ = absl::InfinitePast();
};

// A closed batch on its way to an engine instance. `requests` is in priority order.
struct Batch {
  int instance = 0;  // which engine instance runs it; return it with OnBatchDone
  CloseReason reason = CloseReason::kFull;
  absl::Time closed_at;
  std::vector<std::unique_ptr<Request>> requests;
};

}  // namespace potamoi::server::batcher
