#include "engine/model/mhca.h"

#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"
#include "engine/ops/attention.h"

namespace potamoi::engine {

absl::StatusOr<std::unique_ptr<Mhca>> Mhca::Build(const ModelConfig& cfg, const WeightFile& w,
                                                  int stage) {
  auto m = std::make_unique<Mhca>();
  const int c = cfg.image.dims[stage], hidden = cfg.text.hidden_size;
  m->stage_ = stage;
  m->channels_ = c;
  m->heads_ = cfg.mhsca.heads[stage - 1];
  const std::string p = absl::StrCat("mhca.", stage, ".");
  POTAMOI_ASSIGN_OR_RETURN(m->q_, LoadLinearAsConv(w, p + "q", c, c));
  POTAMOI_ASSIGN_OR_RETURN(m->k_, LoadLinear(w, p + "k", hidden, c));
  POTAMOI_ASSIGN_OR_RETURN(m->v_, LoadLinear(w, p + "v", hidden, c));
  POTAMOI_ASSIGN_OR_RETURN(m->out_, LoadLinearAsConv(w, p + "out", c, c));
  return m;
}

Tensor Mhca::Forward(const ForwardContext& ctx, const Tensor& fused, const Tensor& text,
                     const uint8_t* mask) const {
  const int64_t b = fused.n(), c = channels_, n_tok = fused.plane(), l = text.dim(1),
                dh = c / heads_;
  const Tensor out = ctx.Alloc(fused.shape());
  ArenaScope scope(ctx.arena());
  const Tensor q = ctx.Alloc(fused.shape());
  q_.Run(ctx.op, fused, q);
  const Tensor k = ctx.Alloc({b, l, c}), v = ctx.Alloc({b, l, c});
  k_.Run(ctx.op, text, k);
  v_.Run(ctx.op, text, v);
  ctx.Tap(absl::StrCat("mhca", stage_, ".k"), k);
  ctx.Tap(absl::StrCat("mhca", stage_, ".v"), v);
  const Tensor o = ctx.Alloc(fused.shape());
  MultiHeadAttention(ctx.op,
                     {.batch = b,
                      .heads = heads_,
                      .lq = n_tok,
                      .lk = l,
                      .head_dim = dh,
                      .scale = 1.0f / std::sqrt(static_cast<float>(dh)),
                      .mask = mask,
                      .mask_stride = l},
                     {q.data(), c * n_tok, n_tok, TokenLayout::kChannelMajor},
                     {k.data(), l * c, c, TokenLayout::kTokenMajor},
                     {v.data(), l * c, c, TokenLayout::kTokenMajor},
                     {o.data(), c * n_tok, n_tok, TokenLayout::kChannelMajor});
  std::memcpy(out.data(), fused.data(), fused.numel() * sizeof(float));
  out_.Run(ctx.op, o, out, /*accumulate=*/true);
  ctx.Tap(absl::StrCat("mhca", stage_), out);
  return out;
}

uint64_t Mhca::Macs(int h, int w, int l) const {
  const Shape s{1, channels_, h, w};
  return q_.Macs(s) + out_.Macs(s) + k_.Macs(l) + v_.Macs(l) + 2ull * h * w * l * channels_;
}

}  // namespace potamoi::engine
