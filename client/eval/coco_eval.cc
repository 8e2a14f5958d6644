#include "client/eval/coco_eval.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>

namespace potamoi::client::eval {
namespace {

// Per-sample matching result for one IoU threshold, in the sample's score order.
struct SampleMatches {
  std::vector<double> scores;              // [n_dt] sorted, cut to max_dets
  std::vector<std::vector<bool>> matched;  // [n_iou][n_dt]
  int num_ground_truth = 0;
};

// Indices of `dets` sorted by descending score; stable like numpy's mergesort.
std::vector<size_t> ScoreOrder(const std::vector<Detection>& dets) {
  std::vector<size_t> order(dets.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return dets[a].score > dets[b].score; });
  return order;
}

// COCOeval.evaluateImg for one sample (no crowd, no ignored boxes).
SampleMatches MatchSample(const SampleBoxes& sample, const CocoParams& params) {
  SampleMatches out;
  out.num_ground_truth = static_cast<int>(sample.ground_truth.size());
  std::vector<size_t> order = ScoreOrder(sample.detections);
  if (params.max_dets >= 0 && order.size() > static_cast<size_t>(params.max_dets)) {
    order.resize(params.max_dets);
  }
  const size_t n_dt = order.size(), n_gt = sample.ground_truth.size();
  std::vector<double> ious(n_dt * n_gt);
  for (size_t d = 0; d < n_dt; ++d) {
    out.scores.push_back(sample.detections[order[d]].score);
    for (size_t g = 0; g < n_gt; ++g) {
      ious[d * n_gt + g] = BoxIou(sample.detections[order[d]].box, sample.ground_truth[g]);
    }
  }
  out.matched.assign(params.iou_thresholds.size(), std::vector<bool>(n_dt, false));
  for (size_t t = 0; t < params.iou_thresholds.size(); ++t) {
    std::vector<bool> gt_taken(n_gt, false);
    for (size_t d = 0; d < n_dt; ++d) {
      // pycocotools starts from min(t, 1 - 1e-10) and accepts iou >= the running best.
      double best = std::min(params.iou_thresholds[t], 1 - 1e-10);
      long m = -1;
      for (size_t g = 0; g < n_gt; ++g) {
        if (gt_taken[g]) continue;
        const double iou = ious[d * n_gt + g];
        if (iou < best) continue;
        best = iou;
        m = static_cast<long>(g);
      }
      if (m < 0) continue;
      gt_taken[m] = true;
      out.matched[t][d] = true;
    }
  }
  return out;
}

// COCOeval.accumulate for one IoU threshold: precision at the recall thresholds and the
// final recall, given the merged (score-sorted) match flags.
void AccumulateThreshold(const std::vector<bool>& tps, int n_gt,
                         const std::vector<double>& recall_thresholds, double* ap, double* recall) {
  const size_t nd = tps.size();
  std::vector<double> rc(nd), pr(nd);
  double tp = 0, fp = 0;
  const double eps = std::numeric_limits<double>::epsilon();  // np.spacing(1)
  for (size_t i = 0; i < nd; ++i) {
    if (tps[i]) {
      tp += 1;
    } else {
      fp += 1;
    }
    rc[i] = tp / n_gt;
    pr[i] = tp / (fp + tp + eps);
  }
  *recall = nd > 0 ? rc[nd - 1] : 0;
  for (size_t i = nd; i-- > 1;) {
    if (pr[i] > pr[i - 1]) pr[i - 1] = pr[i];
  }
  double sum = 0;
  for (double thr : recall_thresholds) {
    // searchsorted(rc, thr, side="left"): first index with rc[i] >= thr.
    const size_t pi = std::lower_bound(rc.begin(), rc.end(), thr) - rc.begin();
    sum += pi < nd ? pr[pi] : 0;
  }
  *ap = recall_thresholds.empty() ? -1 : sum / recall_thresholds.size();
}

}  // namespace

std::vector<double> Linspace(double start, double stop, int num) {
  std::vector<double> out;
  if (num <= 0) return out;
  if (num == 1) return {start};
  const double step = (stop - start) / (num - 1);
  for (int i = 0; i < num; ++i) out.push_back(i * step + start);
  out.back() = stop;
  return out;
}

CocoParams DefaultCocoParams() {
  CocoParams p;
  // pycocotools: linspace(.5, 0.95, int(np.round((0.95 - .5) / .05)) + 1).
  p.iou_thresholds = Linspace(0.5, 0.95, 10);
  p.recall_thresholds = Linspace(0.0, 1.0, 101);
  p.max_dets = 100;
  return p;
}

double BoxIou(const Box& a, const Box& b) {
  const double w = std::min(a[2], b[2]) - std::max(a[0], b[0]);
  if (w <= 0) return 0;
  const double h = std::min(a[3], b[3]) - std::max(a[1], b[1]);
  if (h <= 0) return 0;
  const double inter = w * h;
  const double uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return uni > 0 ? inter / uni : 0;
}

CocoResult EvaluateBoxes(const std::vector<SampleBoxes>& samples, const CocoParams& params) {
  CocoResult result;
  const size_t n_iou = params.iou_thresholds.size();
  std::vector<SampleMatches> per_sample;
  per_sample.reserve(samples.size());
  for (const SampleBoxes& s : samples) {
    // evaluateImg returns None for a sample with neither boxes nor detections.
    if (s.ground_truth.empty() && s.detections.empty()) continue;
    per_sample.push_back(MatchSample(s, params));
    result.num_ground_truth += per_sample.back().num_ground_truth;
    result.num_detections += static_cast<int>(per_sample.back().scores.size());
  }
  result.ap_per_iou.assign(n_iou, -1);
  result.recall_per_iou.assign(n_iou, -1);
  if (result.num_ground_truth == 0) return result;

  // Merge all samples' detections: stable sort by score over the concatenation.
  std::vector<double> scores;
  std::vector<std::pair<size_t, size_t>> where;  // (sample, detection)
  for (size_t s = 0; s < per_sample.size(); ++s) {
    for (size_t d = 0; d < per_sample[s].scores.size(); ++d) {
      scores.push_back(per_sample[s].scores[d]);
      where.emplace_back(s, d);
    }
  }
  std::vector<size_t> order(scores.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return scores[a] > scores[b]; });

  double ap_sum = 0, ar_sum = 0;
  for (size_t t = 0; t < n_iou; ++t) {
    std::vector<bool> tps(order.size());
    for (size_t i = 0; i < order.size(); ++i) {
      const auto [s, d] = where[order[i]];
      tps[i] = per_sample[s].matched[t][d];
    }
    AccumulateThreshold(tps, result.num_ground_truth, params.recall_thresholds,
                        &result.ap_per_iou[t], &result.recall_per_iou[t]);
    ap_sum += result.ap_per_iou[t];
    ar_sum += result.recall_per_iou[t];
    // summarize() picks thresholds with np.where(iouThr == p.iouThrs): exact equality.
    if (params.iou_thresholds[t] == 0.5) result.ap50 = result.ap_per_iou[t];
    if (params.iou_thresholds[t] == 0.75) result.ap75 = result.ap_per_iou[t];
  }
  if (n_iou > 0) {
    result.ap = ap_sum / n_iou;
    result.ar = ar_sum / n_iou;
  }
  return result;
}

}  // namespace potamoi::client::eval
