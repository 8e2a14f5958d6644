// Bilinear resize of NCHW planes, F.interpolate(mode="bilinear", align_corners=False,
// size=(oh, ow)) semantics: source coordinate (dst + 0.5) * in/out - 0.5, clamped below
// at 0; the upper neighbour is clamped to the last row/column. With `accumulate` the
// result is added to y (SPPM sums its upsampled bins). Planes split over ctx.pool.
#pragma once

#include "engine/ops/op_context.h"
#include "engine/tensor/tensor.h"

namespace potamoi::engine {

// x [N, C, H, W] -> y [N, C, oh, ow]. Scratch: ctx.scratch (small index tables).
void ResizeBilinear(const OpContext& ctx, const Tensor& x, const Tensor& y,
                    bool accumulate = false);

}  // namespace potamoi::engine
