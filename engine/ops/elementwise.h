// Elementwise arithmetic on float tensors (outputs may alias inputs), split over
// ctx.pool in contiguous chunks:
//   Add(a, b, y)              y = a + b                     (same shapes)
//   Mul(a, b, y)              y = a * b
//   MulChannel(x, s, y)       y[n, c, :] = x[n, c, :] * s[n*C + c]   (s: [N, C, 1, 1])
//   MulSpatial(x, s, y)       y[n, c, p] = x[n, c, p] * s[n, 0, p]   (s: [N, 1, H, W])
//   Blend(x, y, alpha, out)   out = x*alpha + y*(1-alpha), alpha [N, 1, H, W] broadcast
//   ScaleBiasChannel(x, scale, bias, add, y)
//                             y[n, c, :] = (x[n, c, :] (+ add[n, c, :]))*scale[c] + bias[c]
//                             (a depthwise 1x1 conv, optionally of a residual sum)
#pragma once

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

void Add(const OpContext& ctx, const Tensor& a, const Tensor& b, const Tensor& y);
void Mul(const OpContext& ctx, const Tensor& a, const Tensor& b, const Tensor& y);
void MulChannel(const OpContext& ctx, const Tensor& x, const float* s, const Tensor& y);
void MulSpatial(const OpContext& ctx, const Tensor& x, const Tensor& s, const Tensor& y);
void Blend(const OpContext& ctx, const Tensor& x, const Tensor& y, const Tensor& alpha,
           const Tensor& out);
// y = (x + add)*scale[c] + bias[c] per channel of NCHW x; `add` is skipped when empty.
void ScaleBiasChannel(const OpContext& ctx, const Tensor& x, const float* scale, const float* bias,
                      const Tensor& add, const Tensor& y);

}  // namespace potamoi::engine
