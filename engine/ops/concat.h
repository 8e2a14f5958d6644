// Concatenation of NCHW tensors along channels: y [N, sum C_i, H, W]. Copies plane blocks;
// (image, input) pairs split over ctx.pool.
#pragma once

#include <span>

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

void ConcatChannels(const OpContext& ctx, std::span<const Tensor> inputs, const Tensor& y);

}  // namespace potamoi::engine
