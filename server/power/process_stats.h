// The daemon's own resource use, for the CPU power model and the process metrics.
#pragma once

#include <cstdint>

#include "absl/status/statusor.h"

namespace potamoi::server::power {

// User + system CPU seconds of this process, all threads (getrusage).
absl::StatusOr<double> ProcessCpuSeconds();

// Resident set size in bytes (/proc/self/statm).
absl::StatusOr<uint64_t> ResidentMemoryBytes();

}  // namespace potamoi::server::power
