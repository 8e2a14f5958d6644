#include "engine/ops/elementwise.h"

#include <algorithm>

#include "engine/base/check.h"

namespace potamoi::engine {
namespace {

constexpr int64_t kGrain = 1 << 14;

// fn(begin, end) over [0, n) in chunks of kGrain, split over the pool.
template <typename Fn>
void Chunked(const OpContext& ctx, int64_t n, Fn fn) {
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  ParallelForRange(ctx.pool, chunks,
                   [&](int64_t c0, int64_t c1, int) { fn(c0 * kGrain, std::min(n, c1 * kGrain)); });
}

// fn(plane_index, begin, end) over the N*C planes of an NCHW tensor.
template <typename Fn>
void Planes(const OpContext& ctx, const Tensor& x, Fn fn) {
  const int64_t planes = x.n() * x.c(), hw = x.plane();
  ParallelForRange(x.numel() >= kGrain ? ctx.pool : nullptr, planes,
                   [&](int64_t p0, int64_t p1, int) {
                     for (int64_t p = p0; p < p1; ++p) fn(p, p * hw, (p + 1) * hw);
                   });
}

}  // namespace

void Add(const OpContext& ctx, const Tensor& a, const Tensor& b, const Tensor& y) {
  POTAMOI_DCHECK(a.numel() == b.numel() && a.numel() == y.numel());
  const float *pa = a.data(), *pb = b.data();
  float* py = y.data();
  Chunked(ctx, y.numel(), [&](int64_t s, int64_t e) {
    for (int64_t i = s; i < e; ++i) py[i] = pa[i] + pb[i];
  });
}

void Mul(const OpContext& ctx, const Tensor& a, const Tensor& b, const Tensor& y) {
  POTAMOI_DCHECK(a.numel() == b.numel() && a.numel() == y.numel());
  const float *pa = a.data(), *pb = b.data();
  float* py = y.data();
  Chunked(ctx, y.numel(), [&](int64_t s, int64_t e) {
    for (int64_t i = s; i < e; ++i) py[i] = pa[i] * pb[i];
  });
}

void MulChannel(const OpContext& ctx, const Tensor& x, const float* s, const Tensor& y) {
  const float* px = x.data();
  float* py = y.data();
  Planes(ctx, x, [&](int64_t p, int64_t b, int64_t e) {
    const float sc = s[p];
    for (int64_t i = b; i < e; ++i) py[i] = px[i] * sc;
  });
}

void MulSpatial(const OpContext& ctx, const Tensor& x, const Tensor& s, const Tensor& y) {
  POTAMOI_DCHECK(s.c() == 1 && s.plane() == x.plane() && s.n() == x.n());
  const int64_t c = x.c(), hw = x.plane();
  const float* px = x.data();
  float* py = y.data();
  Planes(ctx, x, [&](int64_t p, int64_t b, int64_t e) {
    const float* ps = s.data() + (p / c) * hw;
    for (int64_t i = b; i < e; ++i) py[i] = px[i] * ps[i - b];
  });
}

void Blend(const OpContext& ctx, const Tensor& x, const Tensor& y, const Tensor& alpha,
           const Tensor& out) {
  POTAMOI_DCHECK(x.numel() == y.numel() && alpha.c() == 1 && alpha.plane() == x.plane());
  const int64_t c = x.c(), hw = x.plane();
  const float *px = x.data(), *py = y.data();
  float* po = out.data();
  Planes(ctx, x, [&](int64_t p, int64_t b, int64_t e) {
    const float* pa = alpha.data() + (p / c) * hw;
    for (int64_t i = b; i < e; ++i) po[i] = px[i] * pa[i - b] + py[i] * (1.0f - pa[i - b]);
  });
}

void ScaleBiasChannel(const OpContext& ctx, const Tensor& x, const float* scale, const float* bias,
                      const Tensor& add, const Tensor& y) {
  const int64_t c = x.c();
  const float* px = x.data();
  const float* pa = add.data();
  float* py = y.data();
  Planes(ctx, x, [&](int64_t p, int64_t b, int64_t e) {
    const float sc = scale[p % c], bi = bias[p % c];
    if (pa) {
      for (int64_t i = b; i < e; ++i) py[i] = (px[i] + pa[i]) * sc + bi;
    } else {
      for (int64_t i = b; i < e; ++i) py[i] = px[i] * sc + bi;
    }
  });
}

}  // namespace potamoi::engine
