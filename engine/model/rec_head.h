// REC head of one pyramid level (YOLOv8 decoupled head; docs/model-format.md §4.7):
//   box: conv3x3 SiLU -> conv3x3 SiLU -> conv1x1 (4*reg_max)
//   cls: conv3x3 SiLU -> conv3x3 SiLU -> conv1x1 (nc)
// Output [B, 4*reg_max + nc, H, W] = [box | cls]. The two first convs read the same
// input and are stacked into one conv (one im2col, one wider GEMM); the 1x1 convs write
// straight into the output's channel slices. Tap rec{l}.
#pragma once

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class RecHead {
 public:
  static absl::StatusOr<RecHead> Build(const ModelConfig& cfg, const WeightFile& w, int level,
                                       int in_channels);
  // x [B, C_l, H, W] -> out [B, 4*reg_max + nc, H, W] (preallocated).
  void Forward(const ForwardContext& ctx, const Tensor& x, const Tensor& out) const;
  uint64_t Macs(int h, int w) const;
  int out_channels() const { return box_out_ + cls_out_; }

 private:
  int level_ = 0, in_ = 0, c2_ = 0, c3_ = 0, box_out_ = 0, cls_out_ = 0;
  Conv2d first_;  // box.0 and cls.0 stacked: in -> c2 + c3
  Conv2d box1_, box2_, cls1_, cls2_;
};

}  // namespace potamoi::engine
