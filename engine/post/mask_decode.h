// RES head decoding: the union mask at the original image size, per-target masks and
// per-target radar statistics.
//
//   MaskDecoder masks;                           // per Engine: reusable buffers
//   masks.DecodeUnion(seg, /*num_classes=*/2, geometry);
//   data::RleMask u = masks.UnionRle();
//   data::RleMask t = masks.TargetRle(box);      // union ∩ box
//   TargetRadar r = masks.TargetRadarStats(box, projected_points);  // mask within box
//   TargetRadar b = BoxRadarStats(box, projected_points, w0, h0, &scratch);  // box only
//
// The union mask mirrors tools/reference/potamoi_ref/decode.py decode_mask: with two
// classes, foreground where l1 - l0 > log(t / (1 - t)) for the model's mask threshold t
// (t = 0.5: l1 > l0, the argmax with ties to background); with more classes the argmax
// (first maximum wins); then crop the letterbox
// content, then nearest-neighbour resize to W0 x H0 exactly as OpenCV's INTER_NEAREST
// (source index floor(dst · (1 / (dst_size / src_size))), clamped; tested against
// cv::resize). The full-resolution mask is never materialised: RLE runs are built per
// source column (a nearest-neighbour upscale repeats rows and columns) and replicated,
// so the cost is O(input pixels + W0 · runs) instead of O(W0 · H0).
//
// The reference has no per-target mask; the engine defines it as the union mask
// restricted to the target's box, the box covering the pixels whose centres lie inside
// it: columns [floor(x1 + 0.5), floor(x2 + 0.5)), rows likewise. The per-target radar
// statistics take the kept radar points (original pixels, not rounded) whose pixel
// (floor(u), floor(v)) is in that mask (TargetRadarStats) or in the box's pixels
// (BoxRadarStats), and report the nearest cluster of them in range (radar_cluster.h):
// its size and median range and radial velocity.
// RLE is COCO's (column-major runs, zeros first) exactly as data::EncodeMask writes it.
// Not thread-safe; one Engine at a time.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "data/rle.h"
#include "engine/api/engine.h"
#include "engine/post/radar_cluster.h"
#include "engine/pre/preprocess_config.h"

namespace potamoi::engine::post {

struct TargetRadar {
  int count = 0;  // returns the statistics are over (the chosen cluster's)
  float range_m = 0, velocity_mps = 0;
  // The cluster was chosen among every point inside the box: BoxRadarStats, or
  // TargetRadarStats when no point fell inside the mask within the box (a missed mask).
  bool from_box = false;
};

// The nearest cluster of the points inside the box, at an original size of width x height
// (the box's pixels as MaskDecoder::BoxPixels); scratch is reused between calls.
TargetRadar BoxRadarStats(const std::array<float, 4>& box,
                          std::span<const PreparedSample::ProjectedPoint> points, int width,
                          int height, std::vector<RadarReturn>* scratch);

class MaskDecoder {
 public:
  // seg: [num_classes, input_h, input_w] logits of one sample. With two classes a pixel is
  // foreground when its foreground probability exceeds fg_threshold (0.5: the argmax).
  void DecodeUnion(const float* seg, int num_classes, const pre::ResizeGeometry& geometry,
                   float fg_threshold = 0.5f);

  // After DecodeUnion: the union mask at original size.
  int width() const { return static_cast<int>(x_src_.size()); }
  int height() const { return static_cast<int>(y_src_.size()); }
  bool At(int x, int y) const { return columns_[x_src_[x] * src_h_ + y_src_[y]] != 0; }
  std::vector<uint8_t> RowMajor() const;  // [H0 * W0], 0/1 (tests, debugging)
  data::RleMask UnionRle() const;
  data::RleMask TargetRle(const std::array<float, 4>& box) const;
  TargetRadar TargetRadarStats(const std::array<float, 4>& box,
                               std::span<const PreparedSample::ProjectedPoint> points);

  // Pixel range [x0, x1) x [y0, y1) a box covers (see the header comment), clipped.
  static std::array<int, 4> BoxPixels(const std::array<float, 4>& box, int width, int height);
  // OpenCV INTER_NEAREST source indices for a resize from src to dst elements.
  static void NearestIndices(int src, int dst, std::vector<int>* out);

 private:
  struct Run {
    uint32_t y0, y1;  // foreground rows [y0, y1) of an original-size column
  };
  data::RleMask Encode(int x0, int x1, int y0, int y1) const;

  int src_w_ = 0, src_h_ = 0;        // content (cropped) size of the input mask
  std::vector<uint8_t> columns_;     // [src_w, src_h]: argmax, column-major
  std::vector<int> x_src_, y_src_;   // original pixel -> source column / row
  std::vector<Run> runs_;            // foreground runs per source column, in rows of H0
  std::vector<uint32_t> run_begin_;  // [src_w + 1] offsets into runs_
  std::vector<RadarReturn> returns_;
};

}  // namespace potamoi::engine::post
