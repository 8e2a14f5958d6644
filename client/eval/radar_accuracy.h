// How close the per-target radar answers (range_m, radial_velocity_mps) come to the
// annotated objects' distance and radial velocity, for the targets the boxes found.
//
//   RadarAccuracy r = ScoreRadar(annotations, predictions);   // score >= 0.25, IoU >= 0.5
//   RadarAccuracy m = ScoreRadar(annotations, predictions, 0.12);  // a model's own cut
//
// Each ground-truth target with a scene object (the annotation's `objects`, matched by
// instance) takes the highest-scoring predicted box with score >= min_score that overlaps
// it at IoU >= 0.5; the prediction's range counts when it carries radar
// (radar_point_count > 0). min_score defaults to a fixed 0.25 (YOLOv8's deployment
// default), so that models with different serving thresholds compare on the same cut;
// pass a model's `score_threshold` (GetModelInfo) to describe what a caller with default
// options gets from it. A box may serve two overlapping targets (each is scored on its own
// object). Annotations without `objects` (real WaterVG) contribute nothing.
//
// tools/reference/range_estimators.py --predictions computes the same range figures (its
// "reported" row).
// Thread-safe: pure functions.
#pragma once

#include <vector>

#include "client/eval/predictions.h"
#include "data/sample.h"
#include "nlohmann/json.hpp"

namespace potamoi::client::eval {

inline constexpr double kDefaultRadarMinScore = 0.25;

struct RadarAccuracy {
  double min_score = kDefaultRadarMinScore;  // the score cut the boxes were taken at
  int targets = 0;                           // ground-truth targets with a scene object
  int found = 0;                             // of those, found by a predicted box
  int with_range = 0;                        // of those, whose box carried radar
  // Over the `with_range` targets; NaN when there are none.
  double range_median_abs_error_m = 0, range_mean_abs_error_m = 0;
  double range_within_2m = 0, range_within_10pct = 0;  // fractions
  double velocity_median_abs_error_mps = 0, velocity_within_0_5mps = 0;
};

RadarAccuracy ScoreRadar(const std::vector<data::Annotation>& annotations,
                         const std::vector<Prediction>& predictions,
                         double min_score = kDefaultRadarMinScore);

// {"min_score", "targets", "found", "with_range", "range_median_abs_error_m", ...}; NaN as null.
nlohmann::ordered_json RadarAccuracyToJson(const RadarAccuracy& r);
// A one-row markdown table.
std::string FormatRadarAccuracy(const RadarAccuracy& r);

}  // namespace potamoi::client::eval
