// Per-pixel statistics over the channel axis (UAFM's spatial attention input):
// mean_c x[n, c, i, j] and max_c x[n, c, i, j], written into channels `out_channel` (mean)
// and `out_channel + 1` (max) of y [N, Cy, H, W], so the 4-channel UAFM stack is built
// without a concat. Images split over ctx.pool.
#pragma once

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

void ChannelMeanMax(const OpContext& ctx, const Tensor& x, const Tensor& y, int out_channel);

}  // namespace potamoi::engine
