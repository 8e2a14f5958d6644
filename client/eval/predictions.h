// Model predictions for a set of samples, as JSON lines (one object per sample), the
// exchange format between `potamoi-client eval --predictions`, the Python reference's
// metrics (tools/reference/potamoi_ref/metrics.py) and `eval --from-predictions`:
//
//   {"id": "000042_1",
//    "targets": [{"box": [x1, y1, x2, y2], "score": 0.91}, ...],
//    "mask": {"size": [height, width], "counts": "<COCO compressed RLE>"}}
//
// Boxes are in original-image pixels with exclusive far edges (as in annotations), best
// first. `mask` is the predicted union mask; it may be absent or null (no mask: all
// background). `counts` may also be a list of run lengths. Other keys are ignored on read
// (the writer adds "range_m", "radial_velocity_mps" and "radar_point_count" per target).
//
// Thread-safe: pure functions.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/eval/coco_eval.h"
#include "data/rle.h"

namespace potamoi::client::eval {

struct PredictedTarget {
  Detection detection;
  // Radar statistics when the server had points in the target (radar_point_count > 0).
  double range_m = 0, radial_velocity_mps = 0;
  int radar_point_count = 0;
};

struct Prediction {
  std::string id;
  std::vector<PredictedTarget> targets;
  data::RleMask mask;  // empty when absent
};

// One line of JSON (no trailing newline). Floats are written in their shortest exact form.
std::string FormatPrediction(const Prediction& p);
// Parses one line. InvalidArgument naming the field on a malformed record.
absl::StatusOr<Prediction> ParsePrediction(std::string_view line);

// Reads a whole file; blank lines are skipped. Errors name the file and 1-based line;
// InvalidArgument for a repeated id, NotFound for a missing file.
absl::StatusOr<std::vector<Prediction>> ReadPredictions(const std::filesystem::path& path);
absl::Status WritePredictions(const std::filesystem::path& path,
                              const std::vector<Prediction>& predictions);

}  // namespace potamoi::client::eval
