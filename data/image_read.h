// How every part of potamoi decodes JPEG/PNG bytes: 3-channel BGR, EXIF orientation
// ignored.
//
//   cv::Mat bgr = cv::imdecode(buf, data::kImageReadFlags);
//
// The camera calibration (K) and WaterVG's boxes and masks refer to the pixel grid the
// file stores, the sensor's. Rotating by an EXIF orientation tag (OpenCV's default) would
// put the projected radar points and the answer's boxes on other pixels than the image the
// model sees, and swap the size the header declares. The reference decodes the same way
// (tools/reference/potamoi_ref/data.py, load_image_rgb).
#pragma once

#include "opencv2/imgcodecs.hpp"

namespace potamoi::data {

inline constexpr int kImageReadFlags = cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION;

}  // namespace potamoi::data
