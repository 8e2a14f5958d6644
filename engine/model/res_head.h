// RES head, PP-LiteSeg decoder with the x8 seg head (docs/model-format.md §4.8):
//   SPPM on P4: Y = relu(conv3x3(sum_k resize(relu(conv1x1(avgpool(P4, bin_k))))))
//   UAFM arms a = 2, 1, 0 on x = P4, P3, P2:
//     x' = conv_x(x); y' = resize(y, x'); s = [mean_c x', max_c x', mean_c y', max_c y'];
//     alpha = sigmoid(att_1(att_0(s))); y = conv_out(x' alpha + y' (1 - alpha))
//   seg8 = cls(conv(y)); seg = resize(seg8, H, W)
// Taps res.sppm, res.arm{a}, res.seg8 (and seg, by the Session).
#pragma once

#include <array>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class ResHead {
 public:
  static absl::StatusOr<ResHead> Build(const ModelConfig& cfg, const WeightFile& w,
                                       const std::array<int, 4>& pan_channels);
  // feats: P2, P3, P4; seg [B, num_classes, H, W] preallocated (the input size).
  void Forward(const ForwardContext& ctx, const Tensor& p2, const Tensor& p3, const Tensor& p4,
               const Tensor& seg) const;
  uint64_t Macs(int h2, int w2) const;

 private:
  struct Arm {
    Conv2d conv_x, att0, att1, conv_out;
  };
  std::vector<int> bins_;
  std::vector<Conv2d> bin_convs_;
  Conv2d sppm_out_;
  std::array<Arm, 3> arms_;
  Conv2d head_conv_, head_cls_;
  int cm_ = 0;
};

}  // namespace potamoi::engine
