// ConvTranspose2d with kernel == stride (k x k, stride k, no padding, groups 1): the
// non-overlapping upsampling of YOLOv6's Transpose (k = 2). NCHW.
//   weight [in, out, k, k] (PyTorch layout), bias [out] or empty
//   y[n, o, k*i + dy, k*j + dx] = bias[o] + sum_c x[n, c, i, j] * weight[c, o, dy, dx]
// One GEMM per block of input rows, Z[pixels, out*k*k] = X[pixels, in] * W, into arena
// scratch, then a scatter into y (x and y may be channel slices). Threads: (image, row
// block) over ctx.pool.
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

class ConvTranspose2d {
 public:
  ConvTranspose2d() = default;
  // InvalidArgument for non-positive sizes or mismatched weight / bias sizes.
  static absl::StatusOr<ConvTranspose2d> Create(int in_channels, int out_channels, int kernel,
                                                std::span<const float> weight,
                                                std::span<const float> bias);
  absl::Status CheckInput(const Shape& input) const;
  Shape OutputShape(const Shape& in) const { return {in[0], out_, in[2] * k_, in[3] * k_}; }
  void Run(const OpContext& ctx, const Tensor& x, const Tensor& y) const;

  int in_channels() const { return in_; }
  int out_channels() const { return out_; }
  uint64_t parameters() const { return weight_.size() + (has_bias_ ? bias_.size() : 0); }
  uint64_t Macs(const Shape& in) const {
    return static_cast<uint64_t>(in[0]) * in[2] * in[3] * in_ * out_ * k_ * k_;
  }

 private:
  int in_ = 0, out_ = 0, k_ = 2;
  std::vector<float> weight_;  // [in, out*k*k]
  std::vector<float> bias_;
  bool has_bias_ = false;
};

}  // namespace potamoi::engine
