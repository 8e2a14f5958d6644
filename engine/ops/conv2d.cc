#include "engine/ops/conv2d.h"

#include <algorithm>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "engine/base/check.h"
#include "engine/ops/gemm.h"

namespace potamoi::engine {
namespace {

// Target size of one im2col chunk (floats): about 1 MiB, so the unfolded patches of a
// chunk stay in L2 while the GEMM reads them.
#ifndef POTAMOI_IM2COL_CHUNK
#define POTAMOI_IM2COL_CHUNK (1 << 18)
#endif
constexpr int64_t kIm2colChunkFloats = POTAMOI_IM2COL_CHUNK;

// Output rows of one chunk: as many as fit the target, but enough chunks for all threads.
int64_t RowsPerChunk(int64_t ho, int64_t wo, int64_t k, int64_t images, int threads) {
  int64_t rows = std::max<int64_t>(1, kIm2colChunkFloats / std::max<int64_t>(1, k * wo));
  const int64_t chunks_wanted = (threads + images - 1) / images;
  rows = std::min(rows, (ho + chunks_wanted - 1) / chunks_wanted);
  return std::clamp<int64_t>(rows, 1, ho);
}

// Output columns [lo, hi) whose input column ox*s - pad + kx lies in [0, w).
inline void ValidRange(int64_t wo, int64_t w, int s, int pad, int kx, int64_t* lo, int64_t* hi) {
  const int64_t off = kx - pad;  // ix = ox*s + off
  *lo = off >= 0 ? 0 : (-off + s - 1) / s;
  *hi = w - off <= 0 ? 0 : std::min<int64_t>(wo, (w - off + s - 1) / s);
  if (*hi < *lo) *hi = *lo;
}

// Unfolds output rows [oy0, oy1) of channels [c0, c0 + cin) of image `x` ([C, H, W]) into
// col: [cin*kh*kw][rows*wo].
void Im2col(const float* x, int64_t h, int64_t w, int64_t c0, int64_t cin, const Conv2dParams& p,
            int64_t wo, int64_t oy0, int64_t oy1, float* col) {
  const int64_t cols = (oy1 - oy0) * wo;
  for (int64_t ci = 0; ci < cin; ++ci) {
    const float* plane = x + (c0 + ci) * h * w;
    for (int ky = 0; ky < p.kernel_h; ++ky) {
      for (int kx = 0; kx < p.kernel_w; ++kx) {
        float* dst = col + ((ci * p.kernel_h + ky) * p.kernel_w + kx) * cols;
        int64_t lo, hi;
        ValidRange(wo, w, p.stride_w, p.pad_w, kx, &lo, &hi);
        for (int64_t oy = oy0; oy < oy1; ++oy, dst += wo) {
          const int64_t iy = oy * p.stride_h - p.pad_h + ky;
          if (iy < 0 || iy >= h || lo >= hi) {
            std::memset(dst, 0, wo * sizeof(float));
            continue;
          }
          const float* src = plane + iy * w + (kx - p.pad_w);
          std::fill(dst, dst + lo, 0.0f);
          if (p.stride_w == 1) {
            std::memcpy(dst + lo, src + lo, (hi - lo) * sizeof(float));
          } else {
            for (int64_t ox = lo; ox < hi; ++ox) dst[ox] = src[ox * p.stride_w];
          }
          std::fill(dst + hi, dst + wo, 0.0f);
        }
      }
    }
  }
}

// One output row of a depthwise conv on a padded plane: o[ox] += sum_k w[k] * r[ox*s + k].
template <int KW>
[[gnu::always_inline]] inline void DepthwiseRowFixed(float* o, const float* r, const float* wk,
                                                     int64_t wo, int s) {
  if (s == 1) {
    for (int64_t ox = 0; ox < wo; ++ox) {
      float acc = o[ox];
      for (int kx = 0; kx < KW; ++kx) acc += wk[kx] * r[ox + kx];
      o[ox] = acc;
    }
  } else {
    for (int64_t ox = 0; ox < wo; ++ox) {
      float acc = o[ox];
      const float* rr = r + ox * s;
      for (int kx = 0; kx < KW; ++kx) acc += wk[kx] * rr[kx];
      o[ox] = acc;
    }
  }
}

[[gnu::always_inline]] inline void DepthwiseRow(float* o, const float* r, const float* wk,
                                                int64_t wo, int s, int kw) {
  switch (kw) {
    case 1:
      DepthwiseRowFixed<1>(o, r, wk, wo, s);
      return;
    case 3:
      DepthwiseRowFixed<3>(o, r, wk, wo, s);
      return;
    case 5:
      DepthwiseRowFixed<5>(o, r, wk, wo, s);
      return;
    case 7:
      DepthwiseRowFixed<7>(o, r, wk, wo, s);
      return;
    default:
      for (int64_t ox = 0; ox < wo; ++ox) {
        float acc = o[ox];
        for (int kx = 0; kx < kw; ++kx) acc += wk[kx] * r[ox * s + kx];
        o[ox] = acc;
      }
  }
}

// One output plane from a zero-padded input plane (row stride wp). Cloned per ISA and
// dispatched by the loader (GCC target_clones / ifunc), so portable builds vectorise the
// inner loop with AVX2 or AVX-512 where the CPU has them.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__AVX512F__)
#define POTAMOI_ISA_CLONES \
  __attribute__((target_clones("arch=skylake-avx512", "arch=haswell", "default")))
#else
#define POTAMOI_ISA_CLONES
#endif
POTAMOI_ISA_CLONES void DepthwisePlane(const float* pad, int64_t wp, const float* wk, int kh,
                                       int kw, int sh, int sw, int64_t ho, int64_t wo, float* out,
                                       bool accumulate) {
  for (int64_t oy = 0; oy < ho; ++oy) {
    float* o = out + oy * wo;
    if (!accumulate)
      for (int64_t ox = 0; ox < wo; ++ox) o[ox] = 0.0f;
    for (int ky = 0; ky < kh; ++ky)
      DepthwiseRow(o, pad + (oy * sh + ky) * wp, wk + ky * kw, wo, sw, kw);
  }
}

}  // namespace

absl::StatusOr<Conv2d> Conv2d::Create(const Conv2dParams& p, std::span<const float> weight,
                                      std::span<const float> bias) {
  if (p.in_channels <= 0 || p.out_channels <= 0 || p.kernel_h <= 0 || p.kernel_w <= 0 ||
      p.stride_h <= 0 || p.stride_w <= 0 || p.pad_h < 0 || p.pad_w < 0 || p.groups <= 0)
    return absl::InvalidArgumentError("conv2d: sizes must be positive (padding non-negative)");
  if (p.in_channels % p.groups != 0 || p.out_channels % p.groups != 0)
    return absl::InvalidArgumentError(absl::StrCat("conv2d: channels ", p.in_channels, "->",
                                                   p.out_channels, " not divisible by groups ",
                                                   p.groups));
  const size_t want =
      static_cast<size_t>(p.out_channels) * (p.in_channels / p.groups) * p.kernel_h * p.kernel_w;
  if (weight.size() != want)
    return absl::InvalidArgumentError(
        absl::StrCat("conv2d: weight has ", weight.size(), " values, expected ", want));
  if (!bias.empty() && bias.size() != static_cast<size_t>(p.out_channels))
    return absl::InvalidArgumentError(
        absl::StrCat("conv2d: bias has ", bias.size(), " values, expected ", p.out_channels));
  Conv2d c;
  c.p_ = p;
  c.weight_.assign(weight.begin(), weight.end());
  c.has_bias_ = !bias.empty();
  c.bias_ = c.has_bias_ ? std::vector<float>(bias.begin(), bias.end())
                        : std::vector<float>(p.out_channels, 0.0f);
  if (p.in_channels / p.groups == 1 && p.groups > 1) {
    c.kernel_ = Kernel::kDepthwise;
  } else if (p.groups == 1 && p.kernel_h == 1 && p.kernel_w == 1 && p.stride_h == 1 &&
             p.stride_w == 1 && p.pad_h == 0 && p.pad_w == 0) {
    c.kernel_ = Kernel::kPointwise;
  } else {
    c.kernel_ = Kernel::kIm2col;
  }
  return c;
}

absl::Status Conv2d::CheckInput(const Shape& in) const {
  if (in.rank() != 4 || in[1] != p_.in_channels)
    return absl::InvalidArgumentError(absl::StrCat("conv2d: expected input [N, ", p_.in_channels,
                                                   ", H, W], got ", in.ToString()));
  const Shape out = OutputShape(in);
  if (out[2] <= 0 || out[3] <= 0)
    return absl::InvalidArgumentError(absl::StrCat(
        "conv2d: input ", in.ToString(), " too small for kernel ", p_.kernel_h, "x", p_.kernel_w));
  return absl::OkStatus();
}

Shape Conv2d::OutputShape(const Shape& in) const {
  return {in[0], p_.out_channels, (in[2] + 2 * p_.pad_h - p_.kernel_h) / p_.stride_h + 1,
          (in[3] + 2 * p_.pad_w - p_.kernel_w) / p_.stride_w + 1};
}

uint64_t Conv2d::Macs(const Shape& in) const {
  const Shape o = OutputShape(in);
  return static_cast<uint64_t>(o[0]) * o[1] * o[2] * o[3] * (p_.in_channels / p_.groups) *
         p_.kernel_h * p_.kernel_w;
}

void Conv2d::Run(const OpContext& ctx, const Tensor& x, const Tensor& y, bool accumulate) const {
  POTAMOI_DCHECK(CheckInput(x.shape()).ok());
  POTAMOI_DCHECK(y.shape() == OutputShape(x.shape()));
  POTAMOI_DCHECK(!accumulate || p_.act == Activation::kNone);
  switch (kernel_) {
    case Kernel::kPointwise:
      RunPointwise(ctx, x, y, accumulate);
      break;
    case Kernel::kIm2col:
      RunIm2col(ctx, x, y, accumulate);
      break;
    case Kernel::kDepthwise:
      RunDepthwise(ctx, x, y, accumulate);
      break;
  }
}

void Conv2d::RunPointwise(const OpContext& ctx, const Tensor& x, const Tensor& y,
                          bool accumulate) const {
  const int64_t images = x.n(), hw = x.plane(), cin = p_.in_channels, cout = p_.out_channels;
  const int threads = ctx.n_threads();
  // Split each image's pixels into enough chunks (multiples of 16) to occupy the pool.
  const int64_t per_image =
      std::max<int64_t>(1, std::min<int64_t>((threads + images - 1) / images, hw / 64));
  const int64_t tasks = images * per_image;
  ParallelForRange(ctx.pool, tasks, [&](int64_t t0, int64_t t1, int) {
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / per_image, part = t % per_image;
      int64_t m0 = hw * part / per_image / 16 * 16,
              m1 = part + 1 == per_image ? hw : hw * (part + 1) / per_image / 16 * 16;
      if (m1 <= m0) continue;
      const float* xb = x.sample_data(b);
      float* yb = y.sample_data(b);
      GemmSingle(false, false, m1 - m0, cout, cin, xb + m0, hw, weight_.data(), cin, yb + m0, hw,
                 accumulate);
      for (int64_t co = 0; co < cout; ++co)
        BiasActivation(p_.act, yb + co * hw + m0, m1 - m0, bias_[co]);
    }
  });
}

void Conv2d::RunIm2col(const OpContext& ctx, const Tensor& x, const Tensor& y,
                       bool accumulate) const {
  POTAMOI_CHECK(ctx.scratch != nullptr);
  const int64_t images = x.n(), h = x.h(), w = x.w(), ho = y.h(), wo = y.w();
  const int64_t g = p_.groups, cin_g = p_.in_channels / g, cout_g = p_.out_channels / g;
  const int64_t k = cin_g * p_.kernel_h * p_.kernel_w;
  const int threads = ctx.n_threads();
  const int64_t rows = RowsPerChunk(ho, wo, k, images, threads);
  const int64_t chunks = (ho + rows - 1) / rows;
  ArenaScope scope(*ctx.scratch);
  const int64_t buf_floats = (rows * wo * k + 15) / 16 * 16;
  float* bufs = ctx.scratch->AllocFloats(buf_floats * threads);
  ParallelForRange(ctx.pool, images * chunks, [&](int64_t t0, int64_t t1, int worker) {
    float* col = bufs + worker * buf_floats;
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / chunks, oy0 = (t % chunks) * rows, oy1 = std::min(ho, oy0 + rows);
      const int64_t cols = (oy1 - oy0) * wo;
      const float* xb = x.sample_data(b);
      float* yb = y.sample_data(b) + oy0 * wo;
      for (int64_t gi = 0; gi < g; ++gi) {
        Im2col(xb, h, w, gi * cin_g, cin_g, p_, wo, oy0, oy1, col);
        float* yg = yb + gi * cout_g * ho * wo;
        GemmSingle(false, false, cols, cout_g, k, col, cols, weight_.data() + gi * cout_g * k, k,
                   yg, ho * wo, accumulate);
        for (int64_t co = 0; co < cout_g; ++co)
          BiasActivation(p_.act, yg + co * ho * wo, cols, bias_[gi * cout_g + co]);
      }
    }
  });
}

void Conv2d::RunDepthwise(const OpContext& ctx, const Tensor& x, const Tensor& y,
                          bool accumulate) const {
  POTAMOI_CHECK(ctx.scratch != nullptr);
  const int64_t images = x.n(), h = x.h(), w = x.w(), ho = y.h(), wo = y.w();
  const int64_t cout = p_.out_channels, mult = cout / p_.groups;
  const int kh = p_.kernel_h, kw = p_.kernel_w, sh = p_.stride_h, sw = p_.stride_w;
  // Padded plane: enough rows/cols for every tap of every output (bottom/right padding
  // may exceed pad when the stride does not divide evenly; extra cells are zero).
  const int64_t hp = std::max<int64_t>(h + 2 * p_.pad_h, (ho - 1) * sh + kh);
  const int64_t wp = std::max<int64_t>(w + 2 * p_.pad_w, (wo - 1) * sw + kw);
  const int threads = ctx.n_threads();
  ArenaScope scope(*ctx.scratch);
  const int64_t buf_floats = (hp * wp + 15) / 16 * 16;
  float* bufs = ctx.scratch->AllocFloats(buf_floats * threads);
  ParallelForRange(ctx.pool, images * cout, [&](int64_t t0, int64_t t1, int worker) {
    float* pad = bufs + worker * buf_floats;
    int64_t padded_plane = -1;  // (image, input channel) currently in `pad`
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / cout, co = t % cout, ci = co / mult;
      const int64_t src_plane = b * p_.in_channels + ci;
      if (src_plane != padded_plane) {
        std::fill(pad, pad + hp * wp, 0.0f);
        const float* src = x.sample_data(b) + ci * h * w;
        for (int64_t iy = 0; iy < h; ++iy)
          std::memcpy(pad + (iy + p_.pad_h) * wp + p_.pad_w, src + iy * w, w * sizeof(float));
        padded_plane = src_plane;
      }
      float* out = y.sample_data(b) + co * ho * wo;
      DepthwisePlane(pad, wp, weight_.data() + co * kh * kw, kh, kw, sh, sw, ho, wo, out,
                     accumulate);
      BiasActivation(p_.act, out, ho * wo, bias_[co]);
    }
  });
}

}  // namespace potamoi::engine
