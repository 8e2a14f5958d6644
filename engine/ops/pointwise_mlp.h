// PointwiseMlp: two fused 1x1 convolutions on NCHW data, processed in pixel chunks so
// the hidden activations never leave the cache:
//   y = W2 act(W1 x + b1) + b2          (or y += ... with accumulate)
// W1 [hidden, in], W2 [out, hidden] (PyTorch conv weights [o, i, 1, 1] or Linear [o, i]).
// This is FastViT's ConvFFN after its depthwise conv (fc1 -> GELU -> fc2, residual add).
//
// Each task takes `chunk` pixels of one image (a multiple of 16), runs the first GEMM into
// per-thread arena scratch [chunk, hidden], applies bias + activation, then the second
// GEMM into y. Equivalent to Conv2d 1x1 twice up to float summation order.
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/activation.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

class PointwiseMlp {
 public:
  PointwiseMlp() = default;
  static absl::StatusOr<PointwiseMlp> Create(int in, int hidden, int out, std::span<const float> w1,
                                             std::span<const float> b1, Activation act,
                                             std::span<const float> w2, std::span<const float> b2);
  // x [N, in, H, W] -> y [N, out, H, W]; both contiguous per sample. Scratch: ctx.scratch.
  void Run(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate = false) const;

  int in() const { return in_; }
  int hidden() const { return hidden_; }
  int out() const { return out_; }
  uint64_t parameters() const { return w1_.size() + b1_.size() + w2_.size() + b2_.size(); }
  uint64_t Macs(int64_t pixels) const {
    return static_cast<uint64_t>(pixels) * hidden_ * (in_ + out_);
  }

 private:
  int in_ = 0, hidden_ = 0, out_ = 0;
  Activation act_ = Activation::kNone;
  std::vector<float> w1_, b1_, w2_, b2_;
};

}  // namespace potamoi::engine
