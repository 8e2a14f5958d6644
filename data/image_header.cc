#include "data/image_header.h"

#include <cstdint>

#include "absl/strings/str_cat.h"

namespace potamoi::data {
namespace {

uint32_t Be16(const unsigned char* p) { return (uint32_t{p[0]} << 8) | p[1]; }
uint32_t Be32(const unsigned char* p) { return (Be16(p) << 16) | Be16(p + 2); }

absl::Status PngSize(std::string_view s, int* width, int* height) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  // 8-byte signature, then the IHDR chunk: length(4) "IHDR"(4) width(4) height(4).
  if (n < 24 || b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') {
    return absl::InvalidArgumentError("image: PNG without a readable IHDR header (truncated?)");
  }
  const uint32_t w = Be32(&b[16]), h = Be32(&b[20]);
  if (w > 0x7fffffff || h > 0x7fffffff) {
    return absl::InvalidArgumentError(absl::StrCat("image: PNG declares ", w, "x", h));
  }
  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  return absl::OkStatus();
}

absl::Status JpegSize(std::string_view s, int* width, int* height) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  size_t i = 2;  // after SOI
  while (i + 4 <= n) {
    if (b[i] != 0xFF) {
      return absl::InvalidArgumentError(
          absl::StrCat("image: corrupt JPEG (expected a marker at byte ", i, ")"));
    }
    const unsigned char marker = b[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // no length field
      i += 2;
      continue;
    }
    const uint32_t len = Be16(&b[i + 2]);
    if (len < 2) return absl::InvalidArgumentError("image: corrupt JPEG (bad segment length)");
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (i + 9 > n) break;
      *height = static_cast<int>(Be16(&b[i + 5]));
      *width = static_cast<int>(Be16(&b[i + 7]));
      return absl::OkStatus();
    }
    if (marker == 0xDA || marker == 0xD9) break;  // scan data before any frame header
    i += 2 + len;
  }
  return absl::InvalidArgumentError("image: JPEG without a frame header (truncated or corrupt)");
}

}  // namespace

bool HasPngOrJpegSignature(std::string_view bytes) {
  return bytes.starts_with("\x89PNG\r\n\x1a\n") || bytes.starts_with("\xFF\xD8\xFF");
}

absl::Status ReadImageHeaderSize(std::string_view bytes, int* width, int* height) {
  if (bytes.starts_with("\x89PNG\r\n\x1a\n")) return PngSize(bytes, width, height);
  if (bytes.starts_with("\xFF\xD8\xFF")) return JpegSize(bytes, width, height);
  return absl::InvalidArgumentError("image: unknown format (expected a JPEG or PNG file)");
}

}  // namespace potamoi::data
