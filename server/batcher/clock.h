// Time source for the batcher, injected so tests can drive time by hand.
//
//   SystemClock clock;                 // production: absl::Now()
//   FakeClock fake(absl::UnixEpoch()); // tests: fake.Advance(absl::Milliseconds(2));
//
// The batcher reads the time only through Clock::Now(). In its threaded mode it also
// waits on a condition variable with the deadline it computed from Now(), so a threaded
// batcher needs a clock that tracks real time (SystemClock); a FakeClock goes with the
// manual mode (BatcherOptions::start_thread = false) where the test calls Pump().
#pragma once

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

class SystemClock final : public Clock {
 public:
  absl::Time Now() const override { return absl::Now(); }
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
