// spdlog set-up for the daemon: human-readable text or JSON lines, and a request-id
// convention. A message that starts with "rid=<id> " is a request's: the text format
// prints it as is, the JSON format moves it to a "request_id" field.
//
//   SetupLogging("json", "info");
//   spdlog::warn("rid={} frame {} rejected: {}", rid, seq, std::string(status.message()));
//   -> {"ts":"2025-01-01T12:00:00.123Z","level":"warning","thread":123,
//       "request_id":"r-42","msg":"frame 7 rejected: ..."}
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "absl/status/status.h"

namespace potamoi::server {

// Replaces the default logger's sink and format (stderr). InvalidArgument for an unknown
// format or level.
absl::Status SetupLogging(const std::string& format, const std::string& level);

// The JSON line for one record (exposed for tests).
std::string FormatJsonLogLine(const std::string& level, const std::string& message,
                              int64_t unix_micros, size_t thread_id);

}  // namespace potamoi::server
