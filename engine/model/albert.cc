#include "engine/model/albert.h"

#include <cmath>
#include <cstring>

#include "engine/base/status_macros.h"
#include "engine/ops/attention.h"

namespace potamoi::engine {

absl::StatusOr<Albert> Albert::Build(const ModelConfig& cfg, const WeightFile& w) {
  const TextEncoderConfig& te = cfg.text;
  Albert m;
  m.vocab_ = te.vocab_size;
  m.embd_ = te.embedding_size;
  m.hidden_ = te.hidden_size;
  m.heads_ = te.num_attention_heads;
  m.inter_ = te.intermediate_size;
  m.layers_ = te.num_hidden_layers;
  m.max_pos_ = te.max_position_embeddings;
  const float eps = te.layer_norm_eps;
  POTAMOI_ASSIGN_OR_RETURN(m.tok_embd_, LoadFloats(w, "txt.tok_embd.weight", {m.vocab_, m.embd_}));
  POTAMOI_ASSIGN_OR_RETURN(m.pos_embd_,
                           LoadFloats(w, "txt.pos_embd.weight", {m.max_pos_, m.embd_}));
  POTAMOI_ASSIGN_OR_RETURN(m.embd_norm_, LoadLayerNorm(w, "txt.embd_norm", m.embd_, eps));
  POTAMOI_ASSIGN_OR_RETURN(m.embd_proj_, LoadLinear(w, "txt.embd_proj", m.embd_, m.hidden_));
  POTAMOI_ASSIGN_OR_RETURN(Linear q, LoadLinear(w, "txt.layer.attn_q", m.hidden_, m.hidden_));
  POTAMOI_ASSIGN_OR_RETURN(Linear k, LoadLinear(w, "txt.layer.attn_k", m.hidden_, m.hidden_));
  POTAMOI_ASSIGN_OR_RETURN(Linear v, LoadLinear(w, "txt.layer.attn_v", m.hidden_, m.hidden_));
  const Linear* parts[] = {&q, &k, &v};
  POTAMOI_ASSIGN_OR_RETURN(m.qkv_, Linear::Stack(parts));
  POTAMOI_ASSIGN_OR_RETURN(m.attn_out_, LoadLinear(w, "txt.layer.attn_out", m.hidden_, m.hidden_));
  POTAMOI_ASSIGN_OR_RETURN(m.attn_norm_, LoadLayerNorm(w, "txt.layer.attn_norm", m.hidden_, eps));
  POTAMOI_ASSIGN_OR_RETURN(
      m.ffn_up_, LoadLinear(w, "txt.layer.ffn_up", m.hidden_, m.inter_, Activation::kGeluTanh));
  POTAMOI_ASSIGN_OR_RETURN(m.ffn_down_, LoadLinear(w, "txt.layer.ffn_down", m.inter_, m.hidden_));
  POTAMOI_ASSIGN_OR_RETURN(m.ffn_norm_, LoadLayerNorm(w, "txt.layer.ffn_norm", m.hidden_, eps));
  return m;
}

void Albert::Forward(const ForwardContext& ctx, int batch, int l, const int32_t* ids,
                     const uint8_t* mask, float* out) const {
  ArenaScope scope(ctx.arena());
  const int64_t rows = static_cast<int64_t>(batch) * l, e = embd_, d = hidden_;
  float* emb = ctx.arena().AllocFloats(rows * e);
  for (int64_t r = 0; r < rows; ++r) {
    const float* tok = tok_embd_.data() + static_cast<int64_t>(ids[r]) * e;
    const float* pos = pos_embd_.data() + (r % l) * e;
    for (int64_t i = 0; i < e; ++i) emb[r * e + i] = tok[i] + pos[i];
  }
  embd_norm_.Run(ctx.op, rows, emb, emb);
  float* h = out;
  embd_proj_.Run(ctx.op, rows, emb, e, h, d);
  float* qkv = ctx.arena().AllocFloats(rows * 3 * d);
  float* attn = ctx.arena().AllocFloats(rows * d);
  float* up = ctx.arena().AllocFloats(rows * inter_);
  const int64_t dh = d / heads_;
  for (int layer = 0; layer < layers_; ++layer) {
    qkv_.Run(ctx.op, rows, h, d, qkv, 3 * d);
    MultiHeadAttention(ctx.op,
                       {.batch = batch,
                        .heads = heads_,
                        .lq = l,
                        .lk = l,
                        .head_dim = dh,
                        .scale = 1.0f / std::sqrt(static_cast<float>(dh)),
                        .mask = mask,
                        .mask_stride = l},
                       {qkv, l * 3 * d, 3 * d, TokenLayout::kTokenMajor},
                       {qkv + d, l * 3 * d, 3 * d, TokenLayout::kTokenMajor},
                       {qkv + 2 * d, l * 3 * d, 3 * d, TokenLayout::kTokenMajor},
                       {attn, l * d, d, TokenLayout::kTokenMajor});
    attn_out_.Run(ctx.op, rows, attn, d, h, d, /*accumulate=*/true);  // h + out(ctx)
    attn_norm_.Run(ctx.op, rows, h, h);                               // a
    ffn_up_.Run(ctx.op, rows, h, d, up, inter_);
    ffn_down_.Run(ctx.op, rows, up, inter_, h, d, /*accumulate=*/true);
    ffn_norm_.Run(ctx.op, rows, h, h);
  }
}

uint64_t Albert::Macs(int l) const {
  const uint64_t L = l;
  const uint64_t per_layer = qkv_.Macs(L) + attn_out_.Macs(L) + ffn_up_.Macs(L) +
                             ffn_down_.Macs(L) + 2 * L * L * static_cast<uint64_t>(hidden_);
  return embd_proj_.Macs(L) + layers_ * per_layer;
}

}  // namespace potamoi::engine
