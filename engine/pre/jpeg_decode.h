// JPEG to RGB through libjpeg(-turbo) directly, so that damaged data is an error:
// OpenCV's imdecode takes libjpeg's warnings ("Premature end of JPEG file", "Corrupt JPEG
// data: premature end of data segment") as success and fills the missing rows with grey,
// which answered a truncated upload as if it were the frame (and let it replace the good
// frame waiting in a latest-only stream).
//
//   cv::Mat rgb;   // width x height: the size data::ReadImageHeaderSize read
//   absl::Status s = DecodeJpegRgb(bytes, width, height, &rgb);  // InvalidArgument on damage
//
// The pixels are OpenCV's for the same file (same library, same defaults: islow IDCT,
// fancy upsampling); tests compare them. Harmless warnings (an unknown JFIF revision,
// padding bytes before a marker in a Huffman file) pass, and so does a single-scan Huffman file that lacks
// only its end-of-image marker (some cameras write none); a progressive, multi-scan or
// arithmetic-coded one without it is refused, since it could have lost data and still
// decode without a warning. A file of more than 500 scans is refused too (each costs a
// pass over the image: thousands of valid refinement scans in a small file take seconds).
// CMYK and YCCK files, rare, are checked here and decoded by OpenCV. Thread-safe: no
// shared state.
#pragma once

#include <cstdint>
#include <span>

#include "absl/status/status.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::engine::pre {

absl::Status DecodeJpegRgb(std::span<const uint8_t> bytes, int width, int height, cv::Mat* rgb);

}  // namespace potamoi::engine::pre
