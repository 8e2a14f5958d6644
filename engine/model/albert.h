// ALBERT text encoder (docs/model-format.md §4.3): token + position embeddings (token type
// 0 folded into the positions by the exporter), LayerNorm, a Linear E -> Hd, then ONE
// shared transformer layer applied num_hidden_layers times:
//   qkv = [q|k|v](h) (one stacked GEMM); a = LN(h + out(attn(q, k, v, mask)));
//   h = LN(a + down(gelu_new(up(a))))
// Token-major [B, L, Hd]; residual adds are fused into the GEMMs (accumulate) and the
// LayerNorms run in place, so h never moves. Padded keys are masked out.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/model/config.h"
#include "engine/model/module.h"

namespace potamoi::engine {

class Albert {
 public:
  static absl::StatusOr<Albert> Build(const ModelConfig& cfg, const WeightFile& w);
  // ids [batch, l] (validated by the caller), mask [batch, l] or null (all real);
  // out [batch, l, hidden] (caller memory), used as the layer's working buffer.
  void Forward(const ForwardContext& ctx, int batch, int l, const int32_t* ids, const uint8_t* mask,
               float* out) const;
  uint64_t Macs(int l) const;  // batch 1, l tokens
  int hidden() const { return hidden_; }

 private:
  int vocab_ = 0, embd_ = 0, hidden_ = 0, heads_ = 0, inter_ = 0, layers_ = 0, max_pos_ = 0;
  std::vector<float> tok_embd_, pos_embd_;  // [V, E], [P, E]
  LayerNorm embd_norm_, attn_norm_, ffn_norm_;
  Linear embd_proj_, qkv_, attn_out_, ffn_up_, ffn_down_;
};

}  // namespace potamoi::engine
