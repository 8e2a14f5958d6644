// MappedFile: a read-only memory mapping of a whole file (POSIX mmap). Move-only; the
// mapping lives until destruction. Thread-safe for concurrent reads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "absl/status/statusor.h"

namespace potamoi::engine {

class MappedFile {
 public:
  // NotFound (no such file), PermissionDenied, FailedPrecondition (a directory), Internal
  // (mmap failure). An empty file maps to an empty span.
  static absl::StatusOr<std::unique_ptr<MappedFile>> Open(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::span<const uint8_t> bytes() const { return {data_, size_}; }
  const std::string& path() const { return path_; }

 private:
  MappedFile() = default;
  std::string path_;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace potamoi::engine
