#include "engine/ops/pointwise_mlp.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "engine/base/check.h"
#include "engine/ops/gemm.h"

#ifndef POTAMOI_MLP_CHUNK
#define POTAMOI_MLP_CHUNK (1 << 17)
#endif

namespace potamoi::engine {
namespace {

// Hidden activations per chunk (floats). Larger chunks amortise the per-call packing of
// W1/W2 by the GEMM; smaller ones keep the chunk in L2.
constexpr int64_t kHiddenChunkFloats = POTAMOI_MLP_CHUNK;

}  // namespace

absl::StatusOr<PointwiseMlp> PointwiseMlp::Create(int in, int hidden, int out,
                                                  std::span<const float> w1,
                                                  std::span<const float> b1, Activation act,
                                                  std::span<const float> w2,
                                                  std::span<const float> b2) {
  if (in <= 0 || hidden <= 0 || out <= 0)
    return absl::InvalidArgumentError("pointwise_mlp: sizes must be positive");
  if (w1.size() != static_cast<size_t>(in) * hidden ||
      w2.size() != static_cast<size_t>(hidden) * out || b1.size() != static_cast<size_t>(hidden) ||
      b2.size() != static_cast<size_t>(out))
    return absl::InvalidArgumentError(
        absl::StrCat("pointwise_mlp: weight sizes do not match ", in, "->", hidden, "->", out));
  PointwiseMlp m;
  m.in_ = in;
  m.hidden_ = hidden;
  m.out_ = out;
  m.act_ = act;
  m.w1_.assign(w1.begin(), w1.end());
  m.b1_.assign(b1.begin(), b1.end());
  m.w2_.assign(w2.begin(), w2.end());
  m.b2_.assign(b2.begin(), b2.end());
  return m;
}

void PointwiseMlp::Run(const OpContext& ctx, const Tensor& x, const Tensor& y,
                       bool accumulate) const {
  POTAMOI_DCHECK(x.rank() == 4 && x.c() == in_ && y.c() == out_ && x.plane() == y.plane() &&
                 x.n() == y.n());
  POTAMOI_CHECK(ctx.scratch != nullptr);
  const int64_t images = x.n(), hw = x.plane();
  const int threads = ctx.n_threads();
  // ~128K floats of hidden activations per chunk (L2), at least 16 pixels, and enough
  // chunks to occupy the pool.
  int64_t chunk = std::max<int64_t>(16, kHiddenChunkFloats / hidden_ / 16 * 16);
  const int64_t want = (threads + images - 1) / images;
  chunk = std::min(chunk, std::max<int64_t>(16, (hw + want - 1) / want + 15) / 16 * 16);
  chunk = std::min(chunk, hw);
  const int64_t chunks = (hw + chunk - 1) / chunk;
  ArenaScope scope(*ctx.scratch);
  const int64_t hf = (chunk * hidden_ + 15) / 16 * 16;
  float* hbufs = ctx.scratch->AllocFloats(hf * threads);
  ParallelForRange(ctx.pool, images * chunks, [&](int64_t t0, int64_t t1, int worker) {
    float* h = hbufs + worker * hf;
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / chunks, p0 = (t % chunks) * chunk, len = std::min(hw, p0 + chunk) - p0;
      const float* xb = x.sample_data(b) + p0;
      float* yb = y.sample_data(b) + p0;
      // H (col-major [len, hidden]) = X (col-major [len, in], ld hw) * W1^T.
      GemmSingle(false, false, len, hidden_, in_, xb, hw, w1_.data(), in_, h, len, false);
      for (int64_t j = 0; j < hidden_; ++j) BiasActivation(act_, h + j * len, len, b1_[j]);
      GemmSingle(false, false, len, out_, hidden_, h, len, w2_.data(), hidden_, yb, hw, accumulate);
      for (int64_t o = 0; o < out_; ++o)
        BiasActivation(Activation::kNone, yb + o * hw, len, b2_[o]);
    }
  });
}

}  // namespace potamoi::engine
