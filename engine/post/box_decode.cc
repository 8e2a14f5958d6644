#include "engine/post/box_decode.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace potamoi::engine::post {
namespace {

float Sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

// Softmax over n bins with stride `step` between bins, then the expectation Σ k·p_k.
float DflSide(const float* logits, int64_t step, int n, float* p) {
  float m = logits[0];
  for (int k = 1; k < n; ++k) m = std::max(m, logits[k * step]);
  float sum = 0;
  for (int k = 0; k < n; ++k) {
    p[k] = std::exp(logits[k * step] - m);
    sum += p[k];
  }
  float e = 0;
  for (int k = 0; k < n; ++k) e += (p[k] / sum) * static_cast<float>(k);
  return e;
}

float BoxArea(const std::array<float, 4>& b) {
  return std::max(b[2] - b[0], 0.0f) * std::max(b[3] - b[1], 0.0f);
}

float BoxIntersection(const std::array<float, 4>& a, const std::array<float, 4>& b) {
  const float w = std::max(std::min(a[2], b[2]) - std::max(a[0], b[0]), 0.0f);
  const float h = std::max(std::min(a[3], b[3]) - std::max(a[1], b[1]), 0.0f);
  return w * h;
}

}  // namespace

float BoxIou(const std::array<float, 4>& a, const std::array<float, 4>& b) {
  const float inter = BoxIntersection(a, b);
  return inter / std::max(BoxArea(a) + BoxArea(b) - inter, 1e-12f);
}

void BoxDecoder::Candidates(std::span<const LevelView> levels, int reg_max, int input_h,
                            float score_threshold, std::vector<Detection>* out) {
  out->clear();
  probs_.resize(reg_max);
  for (const LevelView& lv : levels) {
    const int64_t plane = int64_t{lv.height} * lv.width;
    const int nc = lv.channels - 4 * reg_max;
    const float stride = static_cast<float>(static_cast<double>(input_h) / lv.height);
    for (int i = 0; i < lv.height; ++i) {
      for (int j = 0; j < lv.width; ++j) {
        const int64_t a = int64_t{i} * lv.width + j;
        const float* cls = lv.data + int64_t{4 * reg_max} * plane + a;
        float score = Sigmoid(cls[0]);
        for (int c = 1; c < nc; ++c) score = std::max(score, Sigmoid(cls[c * plane]));
        if (!(score > score_threshold)) continue;
        float d[4];
        for (int s = 0; s < 4; ++s) {
          d[s] = DflSide(lv.data + int64_t{s * reg_max} * plane + a, plane, reg_max, probs_.data());
        }
        const float ax = static_cast<float>(j) + 0.5f, ay = static_cast<float>(i) + 0.5f;
        Detection det;
        det.box = {(ax - d[0]) * stride, (ay - d[1]) * stride, (ax + d[2]) * stride,
                   (ay + d[3]) * stride};
        det.score = score;
        out->push_back(det);
      }
    }
  }
}

void BoxDecoder::Nms(const std::vector<Detection>& dets, float iou_threshold, int max_keep,
                     std::vector<int>* keep) {
  keep->clear();
  order_.resize(dets.size());
  std::iota(order_.begin(), order_.end(), 0);
  std::stable_sort(order_.begin(), order_.end(),
                   [&](int a, int b) { return dets[a].score > dets[b].score; });
  removed_.assign(dets.size(), 0);
  for (size_t i = 0; i < order_.size() && static_cast<int>(keep->size()) < max_keep; ++i) {
    if (removed_[i]) continue;
    keep->push_back(order_[i]);
    const auto& box = dets[order_[i]].box;
    for (size_t k = i + 1; k < order_.size(); ++k) {
      if (!removed_[k] && BoxIou(box, dets[order_[k]].box) > iou_threshold) removed_[k] = 1;
    }
  }
}

void BoxDecoder::Decode(std::span<const LevelView> levels, int reg_max,
                        const pre::ResizeGeometry& g, const BoxDecodeOptions& options,
                        std::vector<Detection>* out) {
  out->clear();
  Candidates(levels, reg_max, g.input_h, options.score_threshold, &candidates_);
  Nms(candidates_, options.iou_threshold, std::max(options.max_targets, 0), &keep_);
  for (int idx : keep_) {
    const Detection& c = candidates_[idx];
    const double x1 = (static_cast<double>(c.box[0]) - g.pad_x) / g.scale_x;
    const double y1 = (static_cast<double>(c.box[1]) - g.pad_y) / g.scale_y;
    const double x2 = (static_cast<double>(c.box[2]) - g.pad_x) / g.scale_x;
    const double y2 = (static_cast<double>(c.box[3]) - g.pad_y) / g.scale_y;
    Detection d;
    d.box = {static_cast<float>(std::clamp(x1, 0.0, static_cast<double>(g.orig_w))),
             static_cast<float>(std::clamp(y1, 0.0, static_cast<double>(g.orig_h))),
             static_cast<float>(std::clamp(x2, 0.0, static_cast<double>(g.orig_w))),
             static_cast<float>(std::clamp(y2, 0.0, static_cast<double>(g.orig_h)))};
    d.score = c.score;
    // No pixel of the frame (a box in the letterbox's bar, a degenerate one): no answer.
    if (!(d.box[2] > d.box[0] && d.box[3] > d.box[1])) continue;
    out->push_back(d);
  }
  SuppressNested(options.nested, options.score_threshold, out);
}

void SuppressNested(const NestedSuppression& params, float score_threshold,
                    std::vector<Detection>* dets) {
  const size_t n = dets->size();
  if (params.factor >= 1 || n < 2) return;
  std::vector<float> scores(n), areas(n);
  for (size_t i = 0; i < n; ++i) {
    scores[i] = (*dets)[i].score;
    areas[i] = BoxArea((*dets)[i].box);
  }
  bool lowered = false;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      if (j == i || scores[j] < params.score_ratio * scores[i] ||
          !(areas[i] < params.area_ratio * areas[j]))
        continue;
      if (BoxIntersection((*dets)[i].box, (*dets)[j].box) >= params.cover * areas[i]) {
        (*dets)[i].score = scores[i] * params.factor;
        lowered = true;
        break;
      }
    }
  }
  if (!lowered) return;
  std::stable_sort(dets->begin(), dets->end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  std::erase_if(*dets,
                [score_threshold](const Detection& d) { return !(d.score > score_threshold); });
}

}  // namespace potamoi::engine::post
