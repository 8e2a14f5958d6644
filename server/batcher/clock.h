// Time source for the batcher and the service, injected so tests can drive time by hand.
//
//   MonotonicClock clock;              // production: real elapsed time, never steps
//   FakeClock fake(absl::UnixEpoch()); // tests: fake.Advance(absl::Milliseconds(2));
//
// The batcher reads the time only through Clock::Now(). In its threaded mode it also
// waits on a condition variable for the interval up to the wake-up it computed from
// Now(), so a threaded batcher needs a clock that tracks real time (MonotonicClock); a
// FakeClock goes with the manual mode (BatcherOptions::start_thread = false) where the
// test calls Pump().
#pragma once

#include <chrono>
#include <mutex>

#include "absl/base/thread_annotations.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace potamoi::server::batcher {

class Clock {
 public:
  virtual ~Clock() = default;
  // Thread-safe. Never goes backwards.
  virtual absl::Time Now() const = 0;
};

// Steady time shown as absl::Time, anchored at the wall clock when the clock was made.
// The wall clock itself can step (NTP, a vessel's first GPS fix after boot): a step back
// would hold queued requests' batch delay open, a step forward expire their deadlines.
class MonotonicClock final : public Clock {
 public:
  MonotonicClock() : wall_origin_(absl::Now()), steady_origin_(std::chrono::steady_clock::now()) {}
  absl::Time Now() const override {
    return wall_origin_ + absl::FromChrono(std::chrono::steady_clock::now() - steady_origin_);
  }

 private:
  const absl::Time wall_origin_;
  const std::chrono::steady_clock::time_point steady_origin_;
};

// A clock that moves only when told to. Thread-safe.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(absl::Time start = absl::UnixEpoch()) : now_(start) {}
  absl::Time Now() const override {
    std::lock_guard<std::mutex> lock(mu_);
    return now_;
  }
  void Advance(absl::Duration d) {
    std::lock_guard<std::mutex> lock(mu_);
    now_ += d;
  }
  void Set(absl::Time t) {
    std::lock_guard<std::mutex> lock(mu_);
    now_ = t;
  }

 private:
  mutable std::mutex mu_;
  absl::Time now_ ABSL_GUARDED_BY(mu_);
};

}  // namespace potamoi::server::batcher
