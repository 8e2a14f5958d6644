// ReadFileBytes: a whole file read into memory (POSIX open/read).
//
// The weights are read, not memory-mapped: a mapping ties the running engine to the file,
// so a model file overwritten in place (`cp new.safetensors model.safetensors`) would
// change the weights under a serving daemon or, truncated first, kill it with SIGBUS.
// The engine instances share one copy (Model is shared), so reading costs one file's
// size in memory, as a mapping touched in full does.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace potamoi::engine {

// NotFound (no such file), PermissionDenied, FailedPrecondition (a directory), Internal
// (another read error). Reads to the end of the file, whatever size it had when opened.
absl::StatusOr<std::vector<uint8_t>> ReadFileBytes(const std::string& path);

}  // namespace potamoi::engine
