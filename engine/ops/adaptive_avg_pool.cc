#include "engine/ops/adaptive_avg_pool.h"

#include "engine/base/check.h"

namespace potamoi::engine {

void AdaptiveAvgPool2d(const OpContext& ctx, const Tensor& x, const Tensor& y) {
  POTAMOI_DCHECK(x.rank() == 4 && y.rank() == 4 && x.n() == y.n() && x.c() == y.c());
  const int64_t h = x.h(), w = x.w(), oh = y.h(), ow = y.w();
  ParallelForRange(x.numel() >= (1 << 15) ? ctx.pool : nullptr, x.n() * x.c(),
                   [&](int64_t p0, int64_t p1, int) {
                     for (int64_t pl = p0; pl < p1; ++pl) {
                       const float* src = x.data() + pl * h * w;
                       float* dst = y.data() + pl * oh * ow;
                       for (int64_t i = 0; i < oh; ++i) {
                         const int64_t y0 = i * h / oh, y1 = ((i + 1) * h + oh - 1) / oh;
                         for (int64_t j = 0; j < ow; ++j) {
                           const int64_t x0 = j * w / ow, x1 = ((j + 1) * w + ow - 1) / ow;
                           float sum = 0;
                           for (int64_t yy = y0; yy < y1; ++yy)
                             for (int64_t xx = x0; xx < x1; ++xx) sum += src[yy * w + xx];
                           dst[i * ow + j] = sum / static_cast<float>((y1 - y0) * (x1 - x0));
                         }
                       }
                     }
                   });
}

}  // namespace potamoi::engine
