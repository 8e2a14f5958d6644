// Conv2d: 2-D convolution on NCHW tensors with bias and a fused activation; dense,
// depthwise (one input channel per group, any channel multiplier) and grouped.
//
//   POTAMOI_ASSIGN_OR_RETURN(Conv2d conv, Conv2d::Create(
//       {.in_channels = 64, .out_channels = 128, .kernel_h = 3, .kernel_w = 3,
//        .stride_h = 2, .stride_w = 2, .pad_h = 1, .pad_w = 1, .act = Activation::kRelu},
//       weight /*[out, in/groups, kh, kw]*/, bias /*[out] or empty*/));
//   conv.Run(ctx, x /*[N, in, H, W]*/, y /*[N, out, Ho, Wo], preallocated*/);
//
// Kernels (chosen at Create):
//   pointwise  1x1, stride 1, no padding, groups 1: one GEMM per image,
//              Y[HW, out] = X[HW, in] * W^T in column-major terms (NCHW needs no copy).
//   im2col     any other dense or grouped conv: output rows are processed in chunks;
//              each chunk's patches are unfolded into per-thread arena scratch
//              ([in/groups*kh*kw, chunk]) and multiplied by the group's weights.
//   depthwise  in/groups == 1: direct convolution per (image, output channel) plane on
//              a zero-padded copy of the input plane; the inner loop over output columns
//              is unit-stride for stride 1 (vectorised), templated on kw = 3, 5, 7.
// Bias and activation are applied per output block while it is in cache. With
// `accumulate`, Run adds conv(x) + bias to y (the activation must be kNone); this fuses
// residual adds such as FastViT's `x + ffn(x)`.
//
// x and y may be channel slices (Tensor::ChannelSlice) of wider tensors.
// Threads: blocks of (image, output rows) or (image, channel) over ctx.pool. Scratch:
// ctx.scratch (required for im2col and depthwise), rewound before returning.
// The weights are copied at Create; a Conv2d is immutable and thread-compatible.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/activation.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

struct Conv2dParams {
  int in_channels = 0, out_channels = 0;
  int kernel_h = 1, kernel_w = 1;
  int stride_h = 1, stride_w = 1;
  int pad_h = 0, pad_w = 0;
  int groups = 1;
  Activation act = Activation::kNone;
};

class Conv2d {
 public:
  enum class Kernel { kPointwise, kIm2col, kDepthwise };

  Conv2d() = default;
  // InvalidArgument for non-positive sizes, channels not divisible by groups, or weight /
  // bias sizes that do not match (bias may be empty: zero).
  static absl::StatusOr<Conv2d> Create(const Conv2dParams& params, std::span<const float> weight,
                                       std::span<const float> bias);

  const Conv2dParams& params() const { return p_; }
  Kernel kernel() const { return kernel_; }
  // InvalidArgument unless `input` is [N, in_channels, H, W] with a non-empty output.
  absl::Status CheckInput(const Shape& input) const;
  Shape OutputShape(const Shape& input) const;
  // y = act(conv(x) + bias), or y += conv(x) + bias with accumulate.
  void Run(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate = false) const;

  uint64_t parameters() const { return weight_.size() + (has_bias_ ? bias_.size() : 0); }
  uint64_t Macs(const Shape& input) const;  // per batch: out*Ho*Wo*(in/groups)*kh*kw*N
  std::span<const float> weight() const { return weight_; }
  std::span<const float> bias() const { return bias_; }

 private:
  void RunPointwise(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) const;
  void RunIm2col(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) const;
  void RunDepthwise(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) const;

  Conv2dParams p_;
  Kernel kernel_ = Kernel::kPointwise;
  std::vector<float> weight_;  // [out, in/groups, kh, kw]
  std::vector<float> bias_;    // [out] (zeros when absent)
  bool has_bias_ = false;
};

}  // namespace potamoi::engine
