// Linear: y = act(x W^T + b) over the last dimension of a token-major tensor
// ([rows, in] or [N, L, in]), PyTorch nn.Linear layout: weight [out, in], bias [out] or
// empty. One GEMM split over the pool (rows or output features, whichever is larger);
// bias and activation are applied per block. With `accumulate`, y += x W^T + b (the
// activation must be kNone), fusing residual adds.
//
// For channel-major data ([N, C, H, W] as tokens) use a 1x1 Conv2d with the same weight.
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/activation.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

class Linear {
 public:
  Linear() = default;
  static absl::StatusOr<Linear> Create(int in_features, int out_features,
                                       std::span<const float> weight, std::span<const float> bias,
                                       Activation act = Activation::kNone);
  // Concatenates the output features of several layers with the same input size (e.g.
  // q, k, v into one [3D, in] GEMM).
  static absl::StatusOr<Linear> Stack(std::span<const Linear* const> parts);

  absl::Status CheckInput(const Shape& input) const;
  Shape OutputShape(const Shape& in) const {
    Shape s = in;
    s[in.rank() - 1] = out_;
    return s;
  }
  void Run(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate = false) const;
  // Raw form: x [rows, in] (row stride ldx), y [rows, out] (row stride ldy).
  void Run(const OpContext& ctx, int64_t rows, const float* x, int64_t ldx, float* y, int64_t ldy,
           bool accumulate = false) const;

  int in_features() const { return in_; }
  int out_features() const { return out_; }
  std::span<const float> weight() const { return weight_; }
  std::span<const float> bias() const { return bias_; }
  uint64_t parameters() const { return weight_.size() + (has_bias_ ? bias_.size() : 0); }
  uint64_t Macs(int64_t rows) const { return static_cast<uint64_t>(rows) * in_ * out_; }

 private:
  int in_ = 0, out_ = 0;
  Activation act_ = Activation::kNone;
  std::vector<float> weight_;  // [out, in]
  std::vector<float> bias_;    // [out]
  bool has_bias_ = false;
};

}  // namespace potamoi::engine
