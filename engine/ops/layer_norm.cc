#include "engine/ops/layer_norm.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace potamoi::engine {

absl::StatusOr<LayerNorm> LayerNorm::Create(int dim, float eps, std::span<const float> gamma,
                                            std::span<const float> beta) {
  if (dim <= 0 || gamma.size() != static_cast<size_t>(dim) ||
      beta.size() != static_cast<size_t>(dim))
    return absl::InvalidArgumentError(absl::StrCat("layer_norm: expected gamma and beta of ", dim,
                                                   " values, got ", gamma.size(), " and ",
                                                   beta.size()));
  LayerNorm l;
  l.dim_ = dim;
  l.eps_ = eps;
  l.gamma_.assign(gamma.begin(), gamma.end());
  l.beta_.assign(beta.begin(), beta.end());
  return l;
}

void LayerNorm::Run(const OpContext& ctx, int64_t rows, const float* x, float* y) const {
  const int64_t d = dim_;
  ParallelForRange(rows * d >= (1 << 15) ? ctx.pool : nullptr, rows,
                   [&](int64_t r0, int64_t r1, int) {
                     for (int64_t r = r0; r < r1; ++r) {
                       const float* xr = x + r * d;
                       float* yr = y + r * d;
                       float sum = 0;
                       for (int64_t i = 0; i < d; ++i) sum += xr[i];
                       const float mean = sum / d;
                       float var = 0;
                       for (int64_t i = 0; i < d; ++i) var += (xr[i] - mean) * (xr[i] - mean);
                       const float inv = 1.0f / std::sqrt(var / d + eps_);
                       for (int64_t i = 0; i < d; ++i)
                         yr[i] = (xr[i] - mean) * inv * gamma_[i] + beta_[i];
                     }
                   });
}

}  // namespace potamoi::engine
