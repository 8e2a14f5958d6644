// ARW, adaptive radar weighting (paper eq. 1-2; docs/model-format.md §4.2), fused into the
// image feature in place:
//   h = gelu(proj(r)); w_ca = softmax_c(mean_hw h) [x C for scaled_softmax]; cw = h * w_ca;
//   w_sa = gelu(spatial(cw)) [B, 1, H, W]; arw = cw * w_sa;   fused += arw
// Taps rad.arw{i} (the ARW output) and fused{i}.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class Arw {
 public:
  // scaled_softmax: channel weights C x softmax (mean 1) instead of the paper's softmax.
  static absl::StatusOr<Arw> Build(const WeightFile& w, int stage, int channels,
                                   bool scaled_softmax);
  // fused [B, C, H, W] += ARW(radar).
  void ForwardAdd(const ForwardContext& ctx, const Tensor& radar, const Tensor& fused) const;
  uint64_t Macs(int h, int w) const;

 private:
  int stage_ = 0, channels_ = 0;
  double channel_gain_ = 1;
  Conv2d proj_, spatial_;
};

}  // namespace potamoi::engine
