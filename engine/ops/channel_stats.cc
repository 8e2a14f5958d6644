#include "engine/ops/channel_stats.h"

#include <algorithm>

#include "engine/base/check.h"

namespace potamoi::engine {

void ChannelMeanMax(const OpContext& ctx, const Tensor& x, const Tensor& y, int out_channel) {
  POTAMOI_DCHECK(x.rank() == 4 && y.rank() == 4 && x.n() == y.n() && x.plane() == y.plane());
  POTAMOI_DCHECK(out_channel + 1 < y.c());
  const int64_t c = x.c(), hw = x.plane();
  // Pixel blocks of 1024 per task keep the running mean/max rows in L1.
  constexpr int64_t kBlock = 1024;
  const int64_t blocks = (hw + kBlock - 1) / kBlock;
  ParallelForRange(x.numel() >= (1 << 15) ? ctx.pool : nullptr, x.n() * blocks,
                   [&](int64_t t0, int64_t t1, int) {
                     for (int64_t t = t0; t < t1; ++t) {
                       const int64_t b = t / blocks, p0 = (t % blocks) * kBlock,
                                     len = std::min(hw, p0 + kBlock) - p0;
                       const float* xb = x.data() + b * c * hw + p0;
                       float* mean = y.data() + (b * y.c() + out_channel) * hw + p0;
                       float* mx = mean + hw;
                       std::copy(xb, xb + len, mean);
                       std::copy(xb, xb + len, mx);
                       for (int64_t ch = 1; ch < c; ++ch) {
                         const float* xc = xb + ch * hw;
                         for (int64_t i = 0; i < len; ++i) {
                           mean[i] += xc[i];
                           mx[i] = std::max(mx[i], xc[i]);
                         }
                       }
                       const float inv = 1.0f / static_cast<float>(c);
                       for (int64_t i = 0; i < len; ++i) mean[i] *= inv;
                     }
                   });
}

}  // namespace potamoi::engine
