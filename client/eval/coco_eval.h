// COCO-style box AP / AR for referring-expression comprehension, computed exactly as
// pycocotools' COCOeval (iouType "bbox") does for a single category and area range "all":
//
//   * each sample is one COCO "image"; its detections are sorted by score (stable, so
//     equal scores keep their input order) and cut to max_dets;
//   * at each IoU threshold detections are matched greedily in that order, each to the
//     unmatched ground-truth box with the highest IoU >= threshold (ties: the last one, as
//     pycocotools keeps any IoU >= its running best);
//   * detections of all samples are then merged (stable sort by score over the
//     concatenation in sample order), precision is made monotone from the right and read
//     at the 101 recall thresholds with searchsorted(side="left");
//   * AP is the mean over IoU thresholds x recall thresholds, AR the mean over IoU
//     thresholds of the final recall.
//
// The thresholds are built like numpy.linspace (start + i * step, the last value set to
// stop), so comparisons at the boundaries give the same answers as NumPy code.
//
// Usage:
//   std::vector<SampleBoxes> samples = ...;   // one per sample, in image-id order
//   CocoResult r = EvaluateBoxes(samples);
//   printf("AP50 %.3f AP50-95 %.3f AR50-95 %.3f\n", r.ap50, r.ap, r.ar);
//
// Everything is a pure function of its arguments (thread-safe).
#pragma once

#include <array>
#include <vector>

namespace potamoi::client::eval {

// [x1, y1, x2, y2) in pixels; width = x2 - x1 (COCO's xywh without the +1).
using Box = std::array<double, 4>;

struct Detection {
  Box box{};
  double score = 0;
};

struct SampleBoxes {
  std::vector<Box> ground_truth;
  std::vector<Detection> detections;  // any order
};

struct CocoParams {
  std::vector<double> iou_thresholds;     // default: linspace(0.5, 0.95, 10)
  std::vector<double> recall_thresholds;  // default: linspace(0, 1, 101)
  int max_dets = 100;
};
CocoParams DefaultCocoParams();

struct CocoResult {
  // -1 (pycocotools' "undefined") when no sample has a ground-truth box.
  double ap = -1;                      // mean over all IoU thresholds (AP50-95 with the defaults)
  double ap50 = -1;                    // at IoU 0.50 (-1 also when 0.5 is not among the thresholds)
  double ap75 = -1;                    // at IoU 0.75 (likewise)
  double ar = -1;                      // mean recall over all IoU thresholds (AR50-95 @ max_dets)
  std::vector<double> ap_per_iou;      // [n_iou], -1 when undefined
  std::vector<double> recall_per_iou;  // [n_iou], -1 when undefined
  int num_ground_truth = 0;
  int num_detections = 0;  // after the per-sample max_dets cut
};

// pycocotools' bbIou for non-crowd boxes: intersection / union of the box areas, 0 when
// they do not overlap (a zero-area union gives 0 rather than NaN).
double BoxIou(const Box& a, const Box& b);

// numpy.linspace(start, stop, num) with endpoint=True.
std::vector<double> Linspace(double start, double stop, int num);

// Evaluates `samples` (in the order COCO would list their image ids).
CocoResult EvaluateBoxes(const std::vector<SampleBoxes>& samples,
                         const CocoParams& params = DefaultCocoParams());

}  // namespace potamoi::client::eval
