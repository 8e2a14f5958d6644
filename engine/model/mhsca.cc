#include "engine/model/mhsca.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"
#include "engine/model/mhca.h"
#include "engine/ops/adaptive_avg_pool.h"
#include "engine/ops/attention.h"
#include "engine/ops/elementwise.h"
#include "engine/ops/resize_bilinear.h"

namespace potamoi::engine {

absl::StatusOr<std::unique_ptr<TextFusion>> BuildTextFusion(const ModelConfig& cfg,
                                                            const WeightFile& w, int stage) {
  if (cfg.mhsca.mode == "mhca") {
    POTAMOI_ASSIGN_OR_RETURN(auto m, Mhca::Build(cfg, w, stage));
    return std::unique_ptr<TextFusion>(std::move(m));
  }
  POTAMOI_ASSIGN_OR_RETURN(auto m, Mhsca::Build(cfg, w, stage));
  return std::unique_ptr<TextFusion>(std::move(m));
}

absl::StatusOr<std::unique_ptr<Mhsca>> Mhsca::Build(const ModelConfig& cfg, const WeightFile& w,
                                                    int stage) {
  auto m = std::make_unique<Mhsca>();
  const int c = cfg.image.dims[stage], hidden = cfg.text.hidden_size;
  m->stage_ = stage;
  m->channels_ = c;
  m->heads_ = cfg.mhsca.heads[stage - 1];
  m->agent_ = cfg.mhsca.agent_size;
  m->hs_ = cfg.input_h / (4 << stage);
  m->ws_ = cfg.input_w / (4 << stage);
  m->max_tokens_ = cfg.max_tokens;
  const std::string p = absl::StrCat("mhsca.", stage, ".");
  POTAMOI_ASSIGN_OR_RETURN(m->q_scale_, LoadFloats(w, p + "q.weight", {c, 1, 1, 1}));
  POTAMOI_ASSIGN_OR_RETURN(m->q_bias_, LoadFloats(w, p + "q.bias", {c}));
  POTAMOI_ASSIGN_OR_RETURN(m->pos_q_, LoadFloats(w, p + "pos_q", {1, c, m->hs_, m->ws_}));
  POTAMOI_ASSIGN_OR_RETURN(m->k_, LoadLinear(w, p + "k", hidden, c));
  POTAMOI_ASSIGN_OR_RETURN(m->v_, LoadLinear(w, p + "v", hidden, c));
  POTAMOI_ASSIGN_OR_RETURN(m->pos_t_, LoadFloats(w, p + "pos_t", {1, cfg.max_tokens, c}));
  POTAMOI_ASSIGN_OR_RETURN(m->out_scale_, LoadFloats(w, p + "out.weight", {c, 1, 1, 1}));
  POTAMOI_ASSIGN_OR_RETURN(m->out_bias_, LoadFloats(w, p + "out.bias", {c}));
  return m;
}

Tensor Mhsca::Forward(const ForwardContext& ctx, const Tensor& fused, const Tensor& text,
                      const uint8_t* mask) const {
  const int64_t b = fused.n(), c = channels_, h = fused.h(), w = fused.w(), n_tok = h * w;
  const int64_t l = text.dim(1), n_ag = static_cast<int64_t>(agent_) * agent_, dh = c / heads_;
  const Tensor out = ctx.Alloc(fused.shape());
  ArenaScope scope(ctx.arena());
  // Q = q(F) + P_S (P_S resized when the feature size differs from the config's).
  const Tensor q = ctx.Alloc(fused.shape());
  ScaleBiasChannel(ctx.op, fused, q_scale_.data(), q_bias_.data(), Tensor(), q);
  Tensor pos(const_cast<float*>(pos_q_.data()), {1, c, hs_, ws_});
  if (h != hs_ || w != ws_) {
    const Tensor resized = ctx.Alloc({1, c, h, w});
    ResizeBilinear(ctx.op, pos, resized);
    pos = resized;
  }
  for (int64_t s = 0; s < b; ++s) Add(ctx.op, q.Sample(s), pos, q.Sample(s));
  // K, V = Linear(text) + P_T[:L].
  const Tensor k = ctx.Alloc({b, l, c}), v = ctx.Alloc({b, l, c});
  k_.Run(ctx.op, text, k);
  v_.Run(ctx.op, text, v);
  const Tensor pt(const_cast<float*>(pos_t_.data()), {1, l, c});
  for (int64_t s = 0; s < b; ++s) {
    Add(ctx.op, k.Sample(s), pt, k.Sample(s));
    Add(ctx.op, v.Sample(s), pt, v.Sample(s));
  }
  ctx.Tap(absl::StrCat("mhsca", stage_, ".k"), k);
  ctx.Tap(absl::StrCat("mhsca", stage_, ".v"), v);
  // Agents and the two attentions.
  const Tensor ag = ctx.Alloc({b, c, agent_, agent_});
  AdaptiveAvgPool2d(ctx.op, q, ag);
  const Tensor va = ctx.Alloc({b, c, agent_, agent_});
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  MultiHeadAttention(ctx.op,
                     {.batch = b,
                      .heads = heads_,
                      .lq = n_ag,
                      .lk = l,
                      .head_dim = dh,
                      .scale = scale,
                      .mask = mask,
                      .mask_stride = l},
                     {ag.data(), c * n_ag, n_ag, TokenLayout::kChannelMajor},
                     {k.data(), l * c, c, TokenLayout::kTokenMajor},
                     {v.data(), l * c, c, TokenLayout::kTokenMajor},
                     {va.data(), c * n_ag, n_ag, TokenLayout::kChannelMajor});
  const Tensor o = ctx.Alloc(fused.shape());
  MultiHeadAttention(
      ctx.op,
      {.batch = b, .heads = heads_, .lq = n_tok, .lk = n_ag, .head_dim = dh, .scale = scale},
      {q.data(), c * n_tok, n_tok, TokenLayout::kChannelMajor},
      {ag.data(), c * n_ag, n_ag, TokenLayout::kChannelMajor},
      {va.data(), c * n_ag, n_ag, TokenLayout::kChannelMajor},
      {o.data(), c * n_tok, n_tok, TokenLayout::kChannelMajor});
  ScaleBiasChannel(ctx.op, o, out_scale_.data(), out_bias_.data(), fused, out);
  ctx.Tap(absl::StrCat("mhsca", stage_), out);
  return out;
}

uint64_t Mhsca::Macs(int h, int w, int l) const {
  // As the reference counter: the depthwise 1x1 convs (N*C each), the K/V Linears and the
  // attention matmuls 2*n*L*C + 2*N*n*C.
  const uint64_t n_tok = static_cast<uint64_t>(h) * w, c = channels_,
                 n_ag = static_cast<uint64_t>(agent_) * agent_;
  return 2 * n_tok * c + k_.Macs(l) + v_.Macs(l) + 2 * n_ag * l * c + 2 * n_tok * n_ag * c;
}

}  // namespace potamoi::engine
