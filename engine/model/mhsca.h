// MHSCA, multi-head sensor-text agent cross attention (paper eq. 3-7; docs/model-format.md
// §4.4), on F = fused{i} [B, C, H, W] and text h [B, L, hidden]:
//   Q  = q(F) + pos_q                  depthwise 1x1 + P_S (channel-major [C, N])
//   K  = k(h) + pos_t[:L], V likewise  Linear hidden->C (text projection folded) + P_T
//   Ag = avgpool(Q, A)                 agents [C, A*A] (channel-major)
//   VA = attn(Ag, K, V, mask)          [C, A*A]
//   O  = attn(Q, Ag, VA)               [C, N]
//   out = (O + F) * w_out + b_out      depthwise 1x1 of the residual sum
// heads n_i, head dim d = C/n_i, scale d^-1/2. Taps mhsca{i}.k, mhsca{i}.v, mhsca{i}.
#pragma once

#include <vector>

#include "engine/model/fusion.h"

namespace potamoi::engine {

class Mhsca : public TextFusion {
 public:
  static absl::StatusOr<std::unique_ptr<Mhsca>> Build(const ModelConfig& cfg, const WeightFile& w,
                                                      int stage);
  Tensor Forward(const ForwardContext& ctx, const Tensor& fused, const Tensor& text,
                 const uint8_t* mask) const override;
  uint64_t Macs(int h, int w, int l) const override;

 private:
  int stage_ = 0, channels_ = 0, heads_ = 0, agent_ = 7, hs_ = 0, ws_ = 0, max_tokens_ = 0;
  std::vector<float> q_scale_, q_bias_, pos_q_, pos_t_, out_scale_,
      out_bias_;  // pos_q [C,Hs,Ws], pos_t [Lmax,C]
  Linear k_, v_;
};

}  // namespace potamoi::engine
