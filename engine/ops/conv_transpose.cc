#include "engine/ops/conv_transpose.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "engine/base/check.h"
#include "engine/ops/gemm.h"

namespace potamoi::engine {

absl::StatusOr<ConvTranspose2d> ConvTranspose2d::Create(int in_channels, int out_channels,
                                                        int kernel, std::span<const float> weight,
                                                        std::span<const float> bias) {
  if (in_channels <= 0 || out_channels <= 0 || kernel <= 0)
    return absl::InvalidArgumentError("conv_transpose2d: sizes must be positive");
  const size_t want = static_cast<size_t>(in_channels) * out_channels * kernel * kernel;
  if (weight.size() != want)
    return absl::InvalidArgumentError(
        absl::StrCat("conv_transpose2d: weight has ", weight.size(), " values, expected ", want));
  if (!bias.empty() && bias.size() != static_cast<size_t>(out_channels))
    return absl::InvalidArgumentError(absl::StrCat("conv_transpose2d: bias has ", bias.size(),
                                                   " values, expected ", out_channels));
  ConvTranspose2d c;
  c.in_ = in_channels;
  c.out_ = out_channels;
  c.k_ = kernel;
  c.weight_.assign(weight.begin(), weight.end());
  c.has_bias_ = !bias.empty();
  c.bias_ = c.has_bias_ ? std::vector<float>(bias.begin(), bias.end())
                        : std::vector<float>(out_channels, 0.0f);
  return c;
}

absl::Status ConvTranspose2d::CheckInput(const Shape& in) const {
  if (in.rank() != 4 || in[1] != in_)
    return absl::InvalidArgumentError(
        absl::StrCat("conv_transpose2d: expected input [N, ", in_, ", H, W], got ", in.ToString()));
  return absl::OkStatus();
}

void ConvTranspose2d::Run(const OpContext& ctx, const Tensor& x, const Tensor& y) const {
  POTAMOI_DCHECK(CheckInput(x.shape()).ok());
  POTAMOI_DCHECK(y.shape() == OutputShape(x.shape()));
  POTAMOI_CHECK(ctx.scratch != nullptr);
  const int64_t images = x.n(), h = x.h(), w = x.w(), hw = h * w, kk = k_ * k_, ncol = out_ * kk;
  const int threads = ctx.n_threads();
  // Row blocks: ~256K floats of Z each, and enough blocks for the pool.
  int64_t rows = std::max<int64_t>(1, (1 << 18) / std::max<int64_t>(1, w * ncol));
  rows = std::clamp<int64_t>(
      std::min(rows, (h + (threads + images - 1) / images - 1) / ((threads + images - 1) / images)),
      1, h);
  const int64_t blocks = (h + rows - 1) / rows;
  ArenaScope scope(*ctx.scratch);
  const int64_t zf = (rows * w * ncol + 15) / 16 * 16;
  float* zbufs = ctx.scratch->AllocFloats(zf * threads);
  const int64_t wo = w * k_;
  ParallelForRange(ctx.pool, images * blocks, [&](int64_t t0, int64_t t1, int worker) {
    float* z = zbufs + worker * zf;
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / blocks, i0 = (t % blocks) * rows, i1 = std::min(h, i0 + rows);
      const int64_t pix = (i1 - i0) * w;
      const float* xb = x.sample_data(b) + i0 * w;
      // Z (col-major [pix, ncol]) = X (col-major [pix, in], ld hw) * W (row-major [in, ncol]).
      GemmSingle(false, true, pix, ncol, in_, xb, hw, weight_.data(), ncol, z, pix, false);
      float* yb = y.sample_data(b);
      for (int64_t o = 0; o < out_; ++o) {
        for (int dy = 0; dy < k_; ++dy) {
          for (int dx = 0; dx < k_; ++dx) {
            const float* zc = z + ((o * k_ + dy) * k_ + dx) * pix;
            const float bias = bias_[o];
            for (int64_t i = i0; i < i1; ++i) {
              float* yr = yb + o * hw * kk + (i * k_ + dy) * wo + dx;
              const float* zr = zc + (i - i0) * w;
              for (int64_t j = 0; j < w; ++j) yr[j * k_] = zr[j] + bias;
            }
          }
        }
      }
    }
  });
}

}  // namespace potamoi::engine
