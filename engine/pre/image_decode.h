// Camera frame decoding with input caps: the first step of Engine::Prepare.
//
//   cv::Mat rgb;
//   POTAMOI_RETURN_IF_ERROR(DecodeImage(view, /*max_pixels=*/40'000'000, &rgb));
//
// JPEG and PNG files are decoded with cv::imdecode(data::kImageReadFlags: colour, EXIF
// orientation ignored, so the pixels stay in the calibration's grid) and converted to RGB,
// exactly as the reference's data.load_image_rgb (cv2.imread + BGR2RGB) does, so both
// sides see the same pixels. Raw kRgb8 / kBgr8 buffers must be exactly width*height*3
// bytes. The image size is read from the file header and checked against the cap BEFORE
// decoding, so a small file that declares a huge image is rejected without allocating it.
//
// Errors (all InvalidArgument, with what was expected and what was got): empty buffer,
// unknown format (neither JPEG nor PNG), a zero-size or unreadable header, more pixels
// than max_pixels or a side longer than kMaxImageSide, a corrupt file that OpenCV cannot
// decode, raw buffers of the wrong size or with non-positive dimensions. Thread-safe.
#pragma once

#include <cstdint>

#include "absl/status/status.h"
#include "engine/api/engine.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::engine::pre {

// Decodes `view` into *rgb (CV_8UC3, RGB order, continuous). For kRgb8, *rgb is a header
// over view.bytes (no copy; valid while those bytes are); otherwise it owns its pixels.
absl::Status DecodeImage(const ImageView& view, int64_t max_pixels, cv::Mat* rgb);

}  // namespace potamoi::engine::pre
