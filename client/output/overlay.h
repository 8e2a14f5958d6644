// Draws a grounding answer on its camera frame: the union mask as a translucent fill, each
// target's box with its score and radar range / radial velocity, and the radar points
// (projected through the calibration, coloured by radial velocity: red approaching, blue
// moving away, grey still) with "range m / velocity m/s" labels.
//
// Usage:
//   OverlayInput in{targets, union_mask, radar, &calib};
//   cv::Mat out = DrawOverlay(bgr, in);
//   absl::Status s = WritePng("out.png", out);
//
// Thread-safe: pure functions (OpenCV drawing on a copy).
#pragma once

#include <array>
#include <filesystem>
#include <vector>

#include "absl/status/status.h"
#include "data/rle.h"
#include "data/sample.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::client::output {

struct OverlayTarget {
  std::array<double, 4> box{};  // x1, y1, x2, y2 in image pixels
  double score = 0;
  int radar_point_count = 0;  // range / velocity shown only when > 0
  double range_m = 0, radial_velocity_mps = 0;
  bool radar_from_box = false;  // the server took the points of the box, not of the mask
};

struct OverlayInput {
  std::vector<OverlayTarget> targets;
  data::RleMask mask;  // union mask; empty = none
  std::vector<data::RadarPoint> radar;
  const data::Calibration* calibration = nullptr;  // null: use the points' own u, v
};

struct OverlayOptions {
  double mask_alpha = 0.45;
  // Points get a text label when there are at most this many in the image; beyond that
  // only points inside a target box are labelled (still at most this many).
  int max_point_labels = 40;
};

// Returns a new BGR image the size of `bgr`. A mask of another size is skipped.
cv::Mat DrawOverlay(const cv::Mat& bgr, const OverlayInput& input,
                    const OverlayOptions& options = {});

// Writes `image` as PNG (creating parent directories); Internal on failure.
absl::Status WritePng(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace potamoi::client::output
