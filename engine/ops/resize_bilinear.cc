#include "engine/ops/resize_bilinear.h"

#include <algorithm>

#include "engine/base/check.h"

namespace potamoi::engine {
namespace {

// PyTorch's area_pixel_compute_source_index + linear weights for one axis.
void AxisTable(int64_t in, int64_t out, int64_t* i0, int64_t* i1, float* l1) {
  const float scale = static_cast<float>(in) / static_cast<float>(out);
  for (int64_t d = 0; d < out; ++d) {
    float src = scale * (static_cast<float>(d) + 0.5f) - 0.5f;
    if (src < 0) src = 0;
    int64_t lo = static_cast<int64_t>(src);
    if (lo > in - 1) lo = in - 1;
    i0[d] = lo;
    i1[d] = lo + (lo < in - 1 ? 1 : 0);
    l1[d] = src - static_cast<float>(lo);
  }
}

}  // namespace

void ResizeBilinear(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) {
  POTAMOI_DCHECK(x.rank() == 4 && y.rank() == 4 && x.n() == y.n() && x.c() == y.c());
  POTAMOI_CHECK(ctx.scratch != nullptr);
  const int64_t h = x.h(), w = x.w(), oh = y.h(), ow = y.w();
  ArenaScope scope(*ctx.scratch);
  int64_t* yi0 = ctx.scratch->Alloc<int64_t>(oh);
  int64_t* yi1 = ctx.scratch->Alloc<int64_t>(oh);
  float* yl = ctx.scratch->AllocFloats(oh);
  int64_t* xi0 = ctx.scratch->Alloc<int64_t>(ow);
  int64_t* xi1 = ctx.scratch->Alloc<int64_t>(ow);
  float* xl = ctx.scratch->AllocFloats(ow);
  AxisTable(h, oh, yi0, yi1, yl);
  AxisTable(w, ow, xi0, xi1, xl);
  ParallelForRange(y.numel() >= (1 << 14) ? ctx.pool : nullptr, x.n() * x.c(),
                   [&](int64_t p0, int64_t p1, int) {
                     for (int64_t pl = p0; pl < p1; ++pl) {
                       const float* src = x.data() + pl * h * w;
                       float* dst = y.data() + pl * oh * ow;
                       for (int64_t i = 0; i < oh; ++i) {
                         const float* ra = src + yi0[i] * w;
                         const float* rb = src + yi1[i] * w;
                         const float ly = yl[i], hy = 1.0f - ly;
                         float* d = dst + i * ow;
                         for (int64_t j = 0; j < ow; ++j) {
                           const float lx = xl[j], hx = 1.0f - lx;
                           const float v = hy * (hx * ra[xi0[j]] + lx * ra[xi1[j]]) +
                                           ly * (hx * rb[xi0[j]] + lx * rb[xi1[j]]);
                           d[j] = accumulate ? d[j] + v : v;
                         }
                       }
                     }
                   });
}

}  // namespace potamoi::engine
