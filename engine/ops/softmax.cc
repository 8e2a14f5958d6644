#include "engine/ops/softmax.h"

#include <Eigen/Core>
#include <algorithm>
#include <limits>

namespace potamoi::engine {

void SoftmaxRows(float* x, int64_t rows, int64_t cols, float scale, const uint8_t* mask) {
  for (int64_t r = 0; r < rows; ++r) {
    Eigen::Map<Eigen::ArrayXf> a(x + r * cols, cols);
    if (mask == nullptr) {
      const float m = a.maxCoeff();
      a = ((a - m) * scale).exp();
      a *= 1.0f / a.sum();
      continue;
    }
    float m = -std::numeric_limits<float>::infinity();
    for (int64_t j = 0; j < cols; ++j)
      if (mask[j]) m = std::max(m, a[j]);
    if (m == -std::numeric_limits<float>::infinity()) {
      a.setZero();
      continue;
    }
    a = ((a - m) * scale).exp();
    for (int64_t j = 0; j < cols; ++j)
      if (!mask[j]) a[j] = 0.0f;
    a *= 1.0f / a.sum();
  }
}

void Softmax(const OpContext& ctx, const Tensor& x, float scale) {
  const int64_t cols = x.dim(x.rank() - 1), rows = x.numel() / cols;
  ParallelForRange(x.numel() >= (1 << 15) ? ctx.pool : nullptr, rows,
                   [&](int64_t r0, int64_t r1, int) {
                     SoftmaxRows(x.data() + r0 * cols, r1 - r0, cols, scale);
                   });
}

}  // namespace potamoi::engine
