#include "data/file_io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

#include "data/internal/text.h"

namespace potamoi::data {

absl::StatusOr<std::string> ReadFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return absl::InvalidArgumentError(internal::Cat(path.string(), ": is a directory, not a file"));
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    const int err = errno;
    const std::string msg = internal::Cat(path.string(), ": ", std::strerror(err));
    if (err == ENOENT) return absl::NotFoundError(msg);
    if (err == EACCES) return absl::PermissionDeniedError(msg);
    return absl::InternalError(msg);
  }
  std::string out;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) out.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return absl::InternalError(internal::Cat(path.string(), ": read error"));
  return out;
}

absl::StatusOr<std::string> ReadTokenFile(const std::filesystem::path& path,
                                          std::string_view flag) {
  absl::StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) {
    return absl::Status(text.status().code(), internal::Cat(flag, ": ", text.status().message()));
  }
  const std::string_view token = internal::Strip(*text);
  if (token.empty()) {
    return absl::InvalidArgumentError(internal::Cat(flag, " '", path.string(), "' is empty"));
  }
  if (token.find_first_of("\r\n") != std::string_view::npos) {
    return absl::InvalidArgumentError(
        internal::Cat(flag, " '", path.string(), "' holds more than one line"));
  }
  if (absl::Status s = CheckTokenText(token, flag); !s.ok()) {
    return absl::InvalidArgumentError(internal::Cat(s.message(), " (in '", path.string(), "')"));
  }
  return std::string(token);
}

absl::Status CheckTokenText(std::string_view token, std::string_view flag) {
  for (size_t i = 0; i < token.size(); ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c < 0x20 || c > 0x7e) {
      return absl::InvalidArgumentError(
          internal::Cat(flag, ": the token has a byte outside printable ASCII at offset ",
                        std::to_string(i), " (an HTTP/2 header cannot carry it)"));
    }
  }
  return absl::OkStatus();
}

absl::Status WriteFileAtomically(const std::filesystem::path& path, std::string_view bytes) {
  std::error_code ec;
  const auto existing = std::filesystem::symlink_status(path, ec).type();
  // A link, FIFO or device (`--json /dev/stdout`) is written through: renaming over it
  // would replace the link or the device node instead of writing to what it names.
  const bool in_place = existing != std::filesystem::file_type::not_found &&
                        existing != std::filesystem::file_type::none &&
                        existing != std::filesystem::file_type::regular;
  std::filesystem::path tmp = path;
  if (!in_place) tmp += ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return absl::InternalError(internal::Cat(tmp.string(), ": ", std::strerror(errno)));
  }
  const bool wrote = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed) {
    if (!in_place) std::filesystem::remove(tmp, ec);
    return absl::InternalError(internal::Cat(tmp.string(), ": write failed"));
  }
  if (in_place) return absl::OkStatus();
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return absl::InternalError(internal::Cat(path.string(), ": rename failed: ", ec.message()));
  }
  return absl::OkStatus();
}

}  // namespace potamoi::data
