// Scores predictions against WaterVG annotations: REC (COCO box AP50, AP50-95, AR50-95
// via coco_eval.h) and RES (dataset-level mIoU via mask_iou.h, and the mean per-sample
// foreground IoU), for the whole set and per
// sentence pattern, query type and waterway; and the per-target radar answers of the
// whole set against the annotated objects (radar_accuracy.h). The figures and JSON keys are those
// of the Python reference (tools/reference/potamoi_ref/metrics.py), which tests/client checks
// against on the same predictions file.
//
// Usage:
//   POTAMOI_CLIENT_ASSIGN_OR_RETURN(EvalReport r, Evaluate(annotations, predictions));
//   std::cout << FormatReportText(r);
//   nlohmann::ordered_json j = ReportToJson(r);
//
// Samples are evaluated in the order of `annotations` (COCO image-id order). A sample with
// no prediction counts as answered with nothing (all its targets missed, an all-background
// mask); predictions whose id is not among the annotations are ignored. Both are counted
// in the report.
//
// Thread-safe: pure functions.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/eval/coco_eval.h"
#include "client/eval/mask_iou.h"
#include "client/eval/predictions.h"
#include "client/eval/radar_accuracy.h"
#include "data/sample.h"
#include "nlohmann/json.hpp"

namespace potamoi::client::eval {

struct GroupMetrics {
  std::string name;  // "all", or the group value ("question", "number", ...)
  int num_samples = 0;
  CocoResult boxes;
  MaskConfusion masks;
  // Mean over the samples of each one's foreground IoU (the RefCOCO-style per-prompt
  // figure); a sample whose ground truth and prediction are both empty counts 1, as in
  // gRefCOCO. NaN without samples.
  double mean_sample_iou = 0;
  double miou() const { return masks.MeanIou(); }
};

struct EvalReport {
  GroupMetrics overall;
  std::vector<GroupMetrics> by_sentence_pattern;  // enum order, only values present
  std::vector<GroupMetrics> by_query_type;        // likewise
  std::vector<GroupMetrics> by_waterway;          // likewise
  RadarAccuracy radar;                            // whole set, score >= radar_min_score
  int missing_predictions = 0;                    // annotations without a prediction
  int extra_predictions = 0;                      // predictions without an annotation
};

// InvalidArgument when a predicted mask's size differs from its annotation's image size
// or a mask is malformed (the message names the sample id).
absl::StatusOr<EvalReport> Evaluate(const std::vector<data::Annotation>& annotations,
                                    const std::vector<Prediction>& predictions,
                                    const CocoParams& params = DefaultCocoParams(),
                                    double radar_min_score = kDefaultRadarMinScore);

// Markdown tables: overall, by sentence pattern, by query type, by waterway. Metrics in
// percent with two decimals ("n/a" when undefined).
std::string FormatReportText(const EvalReport& report);
// {"overall": {...}, "sentence_pattern": {"question": {...}}, "query_type": {...},
//  "waterway": {...}, "radar": {...}, "missing_predictions": n, "extra_predictions": n};
// metrics as fractions in [0, 1], null when undefined. Each group: samples, ground_truth,
// detections, ap50, ap50_95, ap75, ar50_95, ap_per_iou, recall_per_iou, miou,
// iou_background, iou_foreground, mean_sample_iou, confusion ([[tn, fp], [fn, tp]], rows = ground
// truth).
nlohmann::ordered_json ReportToJson(const EvalReport& report);

}  // namespace potamoi::client::eval
