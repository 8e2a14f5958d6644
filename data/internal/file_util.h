// Whole-file read and atomic write for the dataset files.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace potamoi::data::internal {

// NotFound when the file does not exist; Internal on another read error.
absl::StatusOr<std::string> ReadFile(const std::filesystem::path& path);
// Writes `<path>.tmp` and renames it over `path`; Internal on failure (tmp removed).
absl::Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace potamoi::data::internal
