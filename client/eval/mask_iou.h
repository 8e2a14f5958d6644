// Referring-segmentation mIoU as in Achelous' utils_seg/utils_metrics.py: one 2x2
// confusion matrix (background / foreground) accumulated over every pixel of every sample
// of the set, then IoU per class = diag / (row sum + column sum - diag), and mIoU the mean
// over the classes whose IoU is defined (numpy.nanmean).
//
// Usage:
//   MaskConfusion total;
//   for (...) { POTAMOI_CLIENT_ASSIGN_OR_RETURN(MaskConfusion c, CompareMasks(gt, pred));
//   total.Add(c); } double miou = total.MeanIou();
//
// Thread-safe: pure functions and a value type.
#pragma once

#include <cstdint>

#include "absl/status/statusor.h"
#include "data/rle.h"

namespace potamoi::client::eval {

struct MaskConfusion {
  uint64_t true_negative = 0;   // background in both
  uint64_t false_positive = 0;  // predicted foreground, truly background
  uint64_t false_negative = 0;  // predicted background, truly foreground
  uint64_t true_positive = 0;   // foreground in both

  void Add(const MaskConfusion& other);
  uint64_t total() const { return true_negative + false_positive + false_negative + true_positive; }
  // NaN when the class appears in neither the ground truth nor the prediction.
  double BackgroundIou() const;
  double ForegroundIou() const;
  // Mean of the defined class IoUs; NaN when neither is defined (no pixels at all).
  double MeanIou() const;
};

// Confusion of one sample. `prediction` may be empty (no counts, or 0x0): it then counts
// as all background at the ground truth's size. InvalidArgument when both are non-empty
// and their sizes differ, or when either fails data::Validate.
absl::StatusOr<MaskConfusion> CompareMasks(const data::RleMask& ground_truth,
                                           const data::RleMask& prediction);

}  // namespace potamoi::client::eval
