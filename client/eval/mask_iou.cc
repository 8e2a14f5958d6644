#include "client/eval/mask_iou.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"

namespace potamoi::client::eval {
namespace {

double SafeRatio(uint64_t num, uint64_t den) {
  return den == 0 ? std::numeric_limits<double>::quiet_NaN()
                  : static_cast<double>(num) / static_cast<double>(den);
}

bool IsEmpty(const data::RleMask& m) { return m.counts.empty() || (m.height == 0 && m.width == 0); }

}  // namespace

void MaskConfusion::Add(const MaskConfusion& other) {
  true_negative += other.true_negative;
  false_positive += other.false_positive;
  false_negative += other.false_negative;
  true_positive += other.true_positive;
}

double MaskConfusion::BackgroundIou() const {
  return SafeRatio(true_negative, true_negative + false_positive + false_negative);
}

double MaskConfusion::ForegroundIou() const {
  return SafeRatio(true_positive, true_positive + false_positive + false_negative);
}

double MaskConfusion::MeanIou() const {
  const double bg = BackgroundIou(), fg = ForegroundIou();
  if (std::isnan(bg)) return fg;
  if (std::isnan(fg)) return bg;
  return (bg + fg) / 2;
}

absl::StatusOr<MaskConfusion> CompareMasks(const data::RleMask& ground_truth,
                                           const data::RleMask& prediction) {
  POTAMOI_CLIENT_RETURN_IF_ERROR(data::Validate(ground_truth));
  const uint64_t pixels =
      static_cast<uint64_t>(ground_truth.height) * static_cast<uint64_t>(ground_truth.width);
  const uint64_t gt_area = ground_truth.Area();
  MaskConfusion c;
  if (IsEmpty(prediction)) {
    c.false_negative = gt_area;
    c.true_negative = pixels - gt_area;
    return c;
  }
  POTAMOI_CLIENT_RETURN_IF_ERROR(data::Validate(prediction));
  if (prediction.height != ground_truth.height || prediction.width != ground_truth.width) {
    return absl::InvalidArgumentError(absl::StrCat(
        "predicted mask: expected size [", ground_truth.height, ", ", ground_truth.width,
        "], got [", prediction.height, ", ", prediction.width, "]"));
  }
  const uint64_t pred_area = prediction.Area();
  const uint64_t inter = data::IntersectionArea(ground_truth, prediction);
  c.true_positive = inter;
  c.false_positive = pred_area - inter;
  c.false_negative = gt_area - inter;
  c.true_negative = pixels - pred_area - gt_area + inter;
  return c;
}

}  // namespace potamoi::client::eval
