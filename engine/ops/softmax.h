// Softmax over rows of a row-major [rows, cols] matrix, in place:
//   x[r, j] = exp(scale*x[r, j] - m) / sum_k exp(scale*x[r, k] - m),  m = max_j scale*x[r, j]
// With a key mask ([cols], 0 = excluded), excluded columns get probability 0 (the limit of
// an additive -inf bias; identical in float32 to the reference's -10000 bias whenever a row
// has at least one included column). A row with no included column becomes all zeros.
#pragma once

#include <cstdint>

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

// One thread.
void SoftmaxRows(float* x, int64_t rows, int64_t cols, float scale = 1.0f,
                 const uint8_t* mask = nullptr);
// Over the last dimension of `x`, rows split over ctx.pool.
void Softmax(const OpContext& ctx, const Tensor& x, float scale = 1.0f);

}  // namespace potamoi::engine
