// Multi-head scaled dot-product attention with an optional key padding mask:
//   for each sample b and head h:  O_h = softmax(scale * Q_h K_h^T, masked) V_h
// Q: [lq, heads*head_dim], K and V: [lk, heads*head_dim], O: [lq, heads*head_dim]; head h
// uses features [h*head_dim, (h+1)*head_dim) of each. Every operand is a strided view in
// one of two layouts, so callers need no transposes:
//   kTokenMajor    element (token t, feature d) at data[t*ld + d]   ([L, D] rows, NLD)
//   kChannelMajor  element (token t, feature d) at data[d*ld + t]   ([D, L], i.e. NCHW
//                  feature maps with the H*W pixels as tokens)
// `ld` is the token stride (token-major; e.g. 3D inside a fused qkv buffer) or channel
// stride (channel-major; e.g. H*W). K and V share a layout.
//
// mask: [batch, lk] (row stride mask_stride), 1 = attend, 0 = padding; null = no mask. Fully
// masked rows give zero outputs. Work is split over (sample, head, query block) on
// ctx.pool; scores live in per-thread arena scratch ([block, lk] floats). Two GEMMs per
// block (Eigen), the softmax in between.
#pragma once

#include <cstdint>

#include "engine/ops/op_context.h"

namespace potamoi::engine {

enum class TokenLayout { kTokenMajor, kChannelMajor };

struct AttentionOperand {
  const float* data = nullptr;
  int64_t batch_stride = 0;
  int64_t ld = 0;
  TokenLayout layout = TokenLayout::kTokenMajor;
};

struct AttentionOutput {
  float* data = nullptr;
  int64_t batch_stride = 0;
  int64_t ld = 0;
  TokenLayout layout = TokenLayout::kTokenMajor;
};

struct AttentionParams {
  int64_t batch = 1, heads = 1, lq = 0, lk = 0, head_dim = 0;
  float scale = 1.0f;
  const uint8_t* mask = nullptr;  // [batch, mask_stride]
  int64_t mask_stride = 0;
};

void MultiHeadAttention(const OpContext& ctx, const AttentionParams& p, const AttentionOperand& q,
                        const AttentionOperand& k, const AttentionOperand& v,
                        const AttentionOutput& o);

}  // namespace potamoi::engine
