#include "engine/pre/image_tensor.h"

#include <algorithm>

#include "opencv2/imgproc.hpp"

namespace potamoi::engine::pre {

ImageNormalizer::ImageNormalizer(const PreprocessConfig& config) : config_(config) {
  // preprocess.normalize_image, all in float32: (x / 255 - mean) / std.
  for (int c = 0; c < 3; ++c) {
    const float mean = static_cast<float>(config.image_mean[c]);
    const float std = static_cast<float>(config.image_std[c]);
    for (int v = 0; v < 256; ++v) {
      const float x = static_cast<float>(v) / 255.0f;
      lut_[c][v] = (x - mean) / std;
    }
  }
}

int ShrinkFactor(int orig_w, int orig_h, int content_w, int content_h) {
  const int k = std::min(orig_w / content_w, orig_h / content_h);
  return k >= 2 ? k : 1;
}

void ImageNormalizer::Run(const cv::Mat& rgb, const ResizeGeometry& g, cv::Mat* resized,
                          float* out) const {
  const cv::Mat* src = &rgb;
  if (g.content_w != rgb.cols || g.content_h != rgb.rows) {
    cv::Mat shrunk;
    const int k = ShrinkFactor(rgb.cols, rgb.rows, g.content_w, g.content_h);
    if (k > 1) {
      cv::resize(rgb, shrunk, cv::Size(rgb.cols / k, rgb.rows / k), 0, 0, cv::INTER_AREA);
      src = &shrunk;
    }
    cv::resize(*src, *resized, cv::Size(g.content_w, g.content_h), 0, 0, cv::INTER_LINEAR);
    src = resized;
  }
  const int64_t plane = int64_t{g.input_w} * g.input_h;
  float* out_c[3] = {out, out + plane, out + 2 * plane};
  if (g.content_w != g.input_w || g.content_h != g.input_h) {
    for (int c = 0; c < 3; ++c) {
      const float fill = lut_[c][kLetterboxFill];
      std::fill(out_c[c], out_c[c] + plane, fill);
    }
  }
  for (int y = 0; y < g.content_h; ++y) {
    const uint8_t* row = src->ptr<uint8_t>(y);
    const int64_t base = int64_t{y + g.pad_y} * g.input_w + g.pad_x;
    float* r = out_c[0] + base;
    float* gr = out_c[1] + base;
    float* b = out_c[2] + base;
    for (int x = 0; x < g.content_w; ++x) {
      r[x] = lut_[0][row[3 * x]];
      gr[x] = lut_[1][row[3 * x + 1]];
      b[x] = lut_[2][row[3 * x + 2]];
    }
  }
}

}  // namespace potamoi::engine::pre
