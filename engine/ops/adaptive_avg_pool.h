// AdaptiveAvgPool2d (PyTorch semantics) on NCHW: output cell (i, j) averages input rows
// [floor(i*H/oh), ceil((i+1)*H/oh)) and columns [floor(j*W/ow), ceil((j+1)*W/ow)).
// Planes are split over ctx.pool.
#pragma once

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

// x [N, C, H, W] -> y [N, C, oh, ow] (y's shape gives oh, ow).
void AdaptiveAvgPool2d(const OpContext& ctx, const Tensor& x, const Tensor& y);

}  // namespace potamoi::engine
