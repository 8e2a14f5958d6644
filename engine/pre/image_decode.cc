#include "engine/pre/image_decode.h"

#include <exception>

#include "absl/strings/str_cat.h"
#include "data/image_header.h"
#include "data/image_read.h"
#include "engine/pre/jpeg_decode.h"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"

namespace potamoi::engine::pre {
namespace {

absl::Status CheckPixels(int64_t width, int64_t height, int64_t max_pixels) {
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("image: expected a positive size, got ", width, "x", height));
  }
  if (width > kMaxImageSide || height > kMaxImageSide) {
    return absl::InvalidArgumentError(absl::StrCat("image: ", width, "x", height,
                                                   " has a side longer than the ", kMaxImageSide,
                                                   " pixels allowed"));
  }
  if (width * height > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat("image: ", width, "x", height, " = ",
                                                   width * height, " pixels, more than the ",
                                                   max_pixels, " allowed"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status DecodeImage(const ImageView& view, int64_t max_pixels, cv::Mat* rgb) {
  if (view.format == PixelFormat::kEncoded) {
    if (view.bytes.empty()) return absl::InvalidArgumentError("image: empty buffer");
    int w = 0, h = 0;
    if (auto s = data::ReadImageHeaderSize(
            {reinterpret_cast<const char*>(view.bytes.data()), view.bytes.size()}, &w, &h);
        !s.ok())
      return s;
    if (auto s = CheckPixels(w, h, max_pixels); !s.ok()) return s;
    if (view.bytes.size() >= 2 && view.bytes[0] == 0xFF && view.bytes[1] == 0xD8) {
      return DecodeJpegRgb(view.bytes, w, h, rgb);
    }
    cv::Mat bgr;
    try {
      // The Mat header borrows the caller's bytes; imdecode only reads them.
      const cv::Mat buf(1, static_cast<int>(view.bytes.size()), CV_8UC1,
                        const_cast<uint8_t*>(view.bytes.data()));
      bgr = cv::imdecode(buf, data::kImageReadFlags);
      if (bgr.empty()) {
        return absl::InvalidArgumentError("image: corrupt PNG data (decoding failed)");
      }
      // EXIF orientation is ignored, so the decoded size is the header's.
      if (bgr.cols != w || bgr.rows != h) {
        return absl::InvalidArgumentError(
            absl::StrCat("image: header says ", w, "x", h, ", decoded ", bgr.cols, "x", bgr.rows));
      }
      cv::cvtColor(bgr, *rgb, cv::COLOR_BGR2RGB);
    } catch (const std::exception& e) {
      return absl::InvalidArgumentError(absl::StrCat("image: corrupt PNG data: ", e.what()));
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
