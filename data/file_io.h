// Whole-file read and atomic write: the dataset files, and every other file the client
// and server read whole (images, TLS material).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace potamoi::data {

// NotFound when the file does not exist, PermissionDenied when it may not be read,
// InvalidArgument for a directory (an fopen of one succeeds and reads as empty), Internal
// on another read error; the message names the path.
absl::StatusOr<std::string> ReadFile(const std::filesystem::path& path);
// A bearer token as an HTTP/2 header can carry it: InvalidArgument naming `flag` when a
// byte is outside printable ASCII (0x20-0x7E; gRPC aborts a call whose metadata has one).
absl::Status CheckTokenText(std::string_view token, std::string_view flag);
// A secret kept in a file (a bearer token): its text, surrounding whitespace stripped.
// InvalidArgument naming `flag` when the file is empty, holds more than one line (no
// HTTP/2 header can carry a line break) or fails CheckTokenText; ReadFile's errors
// otherwise, prefixed with `flag`.
absl::StatusOr<std::string> ReadTokenFile(const std::filesystem::path& path, std::string_view flag);
// Writes `<path>.tmp` and renames it over `path`, so a reader never sees half a file;
// Internal on failure (tmp removed). An existing `path` that is a symlink, FIFO or device
// (/dev/stdout) is written through in place instead.
absl::Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace potamoi::data
