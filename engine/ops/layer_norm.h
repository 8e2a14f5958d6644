// LayerNorm over the last dimension (nn.LayerNorm): y = (x - mean) / sqrt(var + eps) * g + b,
// biased variance. x and y may alias. Rows are split over ctx.pool.
#pragma once

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

class LayerNorm {
 public:
  LayerNorm() = default;
  static absl::StatusOr<LayerNorm> Create(int dim, float eps, std::span<const float> gamma,
                                          std::span<const float> beta);
  void Run(const OpContext& ctx, int64_t rows, const float* x, float* y) const;
  void Run(const OpContext& ctx, const Tensor& x, const Tensor& y) const {
    Run(ctx, x.numel() / dim_, x.data(), y.data());
  }
  int dim() const { return dim_; }
  uint64_t parameters() const { return 2 * static_cast<uint64_t>(dim_); }

 private:
  int dim_ = 0;
  float eps_ = 1e-5f;
  std::vector<float> gamma_, beta_;
};

}  // namespace potamoi::engine
