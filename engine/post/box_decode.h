// REC head decoding (spec §3): anchors per level, DFL, sigmoid confidence, score
// threshold, greedy NMS, and boxes back to original-image pixels.
//
//   BoxDecoder decoder;                                   // per Engine: reusable scratch
//   decoder.Decode(levels, reg_max, geometry, options, &detections);
//
// Mirrors tools/reference/potamoi_ref/decode.py (decode_boxes) operation by operation in
// float32 — anchors (j + 0.5, i + 0.5) in grid units, stride = input_h / H_level,
// softmax over reg_max bins then Σ k·p_k, x1y1 = (anchor − (l, t))·stride,
// x2y2 = (anchor + (r, b))·stride, score = max over classes of sigmoid(logit), kept when
// score > threshold; NMS over a stable descending sort, suppressing IoU > threshold with
// IoU = inter / max(area_a + area_b − inter, 1e-12); the first max_targets survivors;
// finally ((x − left) / sx, (y − top) / sy) in float64, clipped to [0, W0] × [0, H0] and
// rounded to float32; then the nested-box suppression below, on those boxes.
// Not thread-safe (one Engine at a time); scratch grows to the largest batch seen.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "engine/pre/preprocess_config.h"

namespace potamoi::engine::post {

// One REC level of one sample: [channels, height, width] floats, channels
// = 4·reg_max box logits (sides l, t, r, b; bins inner) followed by nc class logits.
struct LevelView {
  const float* data = nullptr;
  int channels = 0, height = 0, width = 0;
};

struct Detection {
  std::array<float, 4> box{};  // x1, y1, x2, y2
  float score = 0;
};

// After NMS, a box lying mostly inside a larger one that scores at least about as well is
// most likely a part of that object (a pier's end, a ship's cabin, a sail), which IoU-based
// NMS keeps because the two boxes' IoU is small: its score is multiplied by `factor`
// when at least `cover` of its area lies inside a box whose area it is under
// `area_ratio` of and whose score is at least `score_ratio` x its own (scores as NMS left
// them). Then the boxes are sorted again (stable) and those no longer above the score
// threshold dropped. factor 1 turns it off (the struct's default; a model's config
// carries its own: rec_head.nested_*, docs/model-format.md §5).
struct NestedSuppression {
  float factor = 1.0f;
  float cover = 0.7f;
  float area_ratio = 0.9f;
  float score_ratio = 0.5f;
};

struct BoxDecodeOptions {
  float score_threshold = 0.25f;
  float iou_threshold = 0.7f;
  int max_targets = 100;
  NestedSuppression nested;
};

class BoxDecoder {
 public:
  // Appends nothing and returns an empty list when no anchor passes the threshold.
  // `out` is cleared. Boxes in original pixels, best first.
  void Decode(std::span<const LevelView> levels, int reg_max, const pre::ResizeGeometry& geometry,
              const BoxDecodeOptions& options, std::vector<Detection>* out);

  // The steps, exposed for tests. Candidates in input pixels, anchor order.
  void Candidates(std::span<const LevelView> levels, int reg_max, int input_h,
                  float score_threshold, std::vector<Detection>* out);
  // Greedy NMS of `dets` (any order) into `keep` (indices into dets, best first).
  void Nms(const std::vector<Detection>& dets, float iou_threshold, int max_keep,
           std::vector<int>* keep);

 private:
  std::vector<Detection> candidates_;
  std::vector<int> order_, keep_;
  std::vector<uint8_t> removed_;
  std::vector<float> probs_;
};

// NestedSuppression on boxes in any one coordinate frame, best first; as decode.py's
// suppress_nested.
void SuppressNested(const NestedSuppression& params, float score_threshold,
                    std::vector<Detection>* dets);

// IoU as decode.py's box_iou (float32).
float BoxIou(const std::array<float, 4>& a, const std::array<float, 4>& b);

}  // namespace potamoi::engine::post
