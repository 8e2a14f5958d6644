#include "engine/pre/image_decode.h"

#include <exception>

#include "absl/strings/str_cat.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::engine::pre {
namespace {

uint32_t Be16(const uint8_t* p) { return (uint32_t{p[0]} << 8) | p[1]; }
uint32_t Be32(const uint8_t* p) { return (Be16(p) << 16) | Be16(p + 2); }

absl::Status PngSize(std::span<const uint8_t> b, int* width, int* height) {
  // 8-byte signature, then the IHDR chunk: length(4) "IHDR"(4) width(4) height(4).
  if (b.size() < 24 || b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') {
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

absl::Status JpegSize(std::span<const uint8_t> b, int* width, int* height) {
  size_t i = 2;  // after SOI
  while (i + 4 <= b.size()) {
    if (b[i] != 0xFF) {
      return absl::InvalidArgumentError(
          absl::StrCat("image: corrupt JPEG (expected a marker at byte ", i, ")"));
    }
    const uint8_t marker = b[i + 1];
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
      if (i + 9 > b.size()) break;
      *height = static_cast<int>(Be16(&b[i + 5]));
      *width = static_cast<int>(Be16(&b[i + 7]));
      return absl::OkStatus();
    }
    if (marker == 0xDA || marker == 0xD9) break;  // scan data before any frame header
    i += 2 + len;
  }
  return absl::InvalidArgumentError("image: JPEG without a frame header (truncated or corrupt)");
}

absl::Status CheckPixels(int64_t width, int64_t height, int64_t max_pixels) {
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("image: expected a positive size, got ", width, "x", height));
  }
  if (width * height > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat("image: ", width, "x", height, " = ",
                                                   width * height, " pixels, more than the ",
                                                   max_pixels, " allowed"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ReadImageHeaderSize(std::span<const uint8_t> bytes, int* width, int* height) {
  static constexpr uint8_t kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (bytes.size() >= 8 && std::equal(kPng, kPng + 8, bytes.begin())) {
    return PngSize(bytes, width, height);
  }
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) {
    return JpegSize(bytes, width, height);
  }
  return absl::InvalidArgumentError("image: unknown format (expected a JPEG or PNG file)");
}

absl::Status DecodeImage(const ImageView& view, int64_t max_pixels, cv::Mat* rgb) {
  if (view.format == PixelFormat::kEncoded) {
    if (view.bytes.empty()) return absl::InvalidArgumentError("image: empty buffer");
    int w = 0, h = 0;
    if (auto s = ReadImageHeaderSize(view.bytes, &w, &h); !s.ok()) return s;
    if (auto s = CheckPixels(w, h, max_pixels); !s.ok()) return s;
    cv::Mat bgr;
    try {
      // The Mat header borrows the caller's bytes; imdecode only reads them.
      const cv::Mat buf(1, static_cast<int>(view.bytes.size()), CV_8UC1,
                        const_cast<uint8_t*>(view.bytes.data()));
      bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
      if (bgr.empty()) {
        return absl::InvalidArgumentError("image: corrupt JPEG/PNG data (decoding failed)");
      }
      // EXIF orientation may swap the axes; the pixel count is what the cap checked.
      if (int64_t{bgr.cols} * bgr.rows != int64_t{w} * h) {
        return absl::InvalidArgumentError(
            absl::StrCat("image: header says ", w, "x", h, ", decoded ", bgr.cols, "x", bgr.rows));
      }
      cv::cvtColor(bgr, *rgb, cv::COLOR_BGR2RGB);
    } catch (const std::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat("image: corrupt JPEG/PNG data: ", e.what()));
    }
    return absl::OkStatus();
  }
  if (view.format != PixelFormat::kRgb8 && view.format != PixelFormat::kBgr8) {
    return absl::InvalidArgumentError("image: unknown pixel format");
  }
  if (auto s = CheckPixels(view.width, view.height, max_pixels); !s.ok()) return s;
  const int64_t expected = int64_t{view.width} * view.height * 3;
  if (static_cast<int64_t>(view.bytes.size()) != expected) {
    return absl::InvalidArgumentError(absl::StrCat("image: raw ", view.width, "x", view.height,
                                                   "x3 buffer: expected ", expected, " bytes, got ",
                                                   view.bytes.size()));
  }
  const cv::Mat src(view.height, view.width, CV_8UC3, const_cast<uint8_t*>(view.bytes.data()));
  if (view.format == PixelFormat::kRgb8) {
    *rgb = src;  // borrows the caller's pixels: no copy
  } else {
    cv::cvtColor(src, *rgb, cv::COLOR_BGR2RGB);
  }
  return absl::OkStatus();
}

}  // namespace potamoi::engine::pre
