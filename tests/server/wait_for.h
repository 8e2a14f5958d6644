// Polling for tests that wait on other threads, without gRPC (the pipeline test uses it
// alone; tests/integration/server_harness.h re-exports it).
#pragma once

#include <functional>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace potamoi::testing {

// Polls `pred` every millisecond for up to `timeout`; true once it holds.
inline bool WaitFor(const std::function<bool()>& pred, absl::Duration timeout = absl::Seconds(10)) {
  const absl::Time end = absl::Now() + timeout;
  while (absl::Now() < end) {
    if (pred()) return true;
    absl::SleepFor(absl::Milliseconds(1));
  }
  return pred();
}

}  // namespace potamoi::testing
