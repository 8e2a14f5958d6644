// Camera image → model input tensor: resize (stretch, or letterbox per the config) and
// per-channel normalisation, as the reference's preprocess.image_tensor does.
//
//   ImageNormalizer norm(config);                 // per-model lookup tables, immutable
//   norm.Run(rgb, geometry, &scratch, out);       // out: [3, input_h, input_w] floats
//
// Resizing is cv::resize(INTER_LINEAR) on 8-bit RGB, the same OpenCV call as cv2.resize in
// the reference, so the resized bytes are identical. A frame at least twice the content
// size both ways is first box-averaged (INTER_AREA) by ShrinkFactor, as the reference's
// preprocess.resize_content does: bilinear alone reads 2 x 2 source pixels per output
// pixel and aliases a 1920 x 1080 frame at 256 x 448. Normalisation then maps each byte
// through a 256-entry table per channel computed with the reference's arithmetic, so the
// floats are bit-identical too. Letterbox padding is grey kLetterboxFill before
// normalisation. Thread-safe (const); scratch is the caller's.
#pragma once

#include <array>

#include "engine/pre/preprocess_config.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::engine::pre {

inline constexpr int kLetterboxFill = 114;

// The whole factor k >= 2 by which a frame is box-averaged before the bilinear resize to
// content_w x content_h (the largest that keeps it at least that size), or 1.
int ShrinkFactor(int orig_w, int orig_h, int content_w, int content_h);

class ImageNormalizer {
 public:
  explicit ImageNormalizer(const PreprocessConfig& config);

  // rgb: CV_8UC3 of geometry.orig_w x orig_h. out: [3, input_h, input_w]. `resized`
  // is scratch (reused across calls when the size matches).
  void Run(const cv::Mat& rgb, const ResizeGeometry& geometry, cv::Mat* resized, float* out) const;

  // Normalised value of byte v in channel c.
  float Value(int c, int v) const { return lut_[c][v]; }

 private:
  PreprocessConfig config_;
  std::array<std::array<float, 256>, 3> lut_;
};

}  // namespace potamoi::engine::pre
