// MHCA, multi-head cross attention (the paper's ablation; docs/model-format.md §4.5):
//   out = F + out(attn(q(tokens(F)), k(h), v(h), mask))
// q and out are Linear C->C applied to the channel-major pixel tokens (1x1 convs); k, v
// Linear hidden->C (text projection folded). Taps mhca{i}.k, mhca{i}.v, mhca{i}.
#pragma once

#include "engine/model/fusion.h"

namespace potamoi::engine {

class Mhca : public TextFusion {
 public:
  static absl::StatusOr<std::unique_ptr<Mhca>> Build(const ModelConfig& cfg, const WeightFile& w,
                                                     int stage);
  Tensor Forward(const ForwardContext& ctx, const Tensor& fused, const Tensor& text,
                 const uint8_t* mask) const override;
  uint64_t Macs(int h, int w, int l) const override;

 private:
  int stage_ = 0, channels_ = 0, heads_ = 0;
  Conv2d q_, out_;
  Linear k_, v_;
};

}  // namespace potamoi::engine
