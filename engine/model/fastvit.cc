#include "engine/model/fastvit.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "engine/base/check.h"
#include "engine/base/status_macros.h"
#include "engine/ops/attention.h"

namespace potamoi::engine {

absl::StatusOr<FastVit> FastVit::Build(const ModelConfig& cfg, const WeightFile& w) {
  const ImageEncoderConfig& ie = cfg.image;
  FastVit m;
  const int c0 = ie.dims[0];
  POTAMOI_ASSIGN_OR_RETURN(m.stem_[0],
                           LoadConv(w, "img.stem.0", 3, c0, 3, 2, 1, Activation::kGelu));
  POTAMOI_ASSIGN_OR_RETURN(m.stem_[1],
                           LoadConv(w, "img.stem.1", c0, c0, 3, 2, c0, Activation::kGelu));
  POTAMOI_ASSIGN_OR_RETURN(m.stem_[2],
                           LoadConv(w, "img.stem.2", c0, c0, 1, 1, 1, Activation::kGelu));
  for (int s = 0; s < 4; ++s) {
    Stage& st = m.stages_[s];
    const int c = ie.dims[s];
    const int hidden = static_cast<int>(c * ie.mlp_ratio);  // int() truncation, as the reference
    const std::string p = absl::StrCat("img.stages.", s, ".");
    st.channels = c;
    if (s > 0) {
      st.has_down = true;
      POTAMOI_ASSIGN_OR_RETURN(st.down_lk,
                               LoadConv(w, p + "down.lk", ie.dims[s - 1], c, ie.down_patch_size, 2,
                                        ie.dims[s - 1], Activation::kNone));
      POTAMOI_ASSIGN_OR_RETURN(st.down_pw,
                               LoadConv(w, p + "down.pw", c, c, 1, 1, 1, Activation::kGelu));
    }
    if (ie.repcpe[s]) {
      st.has_cpe = true;
      POTAMOI_ASSIGN_OR_RETURN(
          st.cpe, LoadConv(w, p + "cpe", c, c, ie.cpe_kernel, 1, c, Activation::kNone));
    }
    for (int j = 0; j < ie.layers[s]; ++j) {
      const std::string b = absl::StrCat(p, "blocks.", j, ".");
      Block blk;
      blk.attention = ie.mixers[s] == 'A';
      if (blk.attention) {
        blk.head_dim = ie.attn_head_dim;
        blk.heads = c / ie.attn_head_dim;
        POTAMOI_ASSIGN_OR_RETURN(blk.qkv, LoadLinearAsConv(w, b + "attn.qkv", c, 3 * c));
        POTAMOI_ASSIGN_OR_RETURN(blk.proj, LoadLinearAsConv(w, b + "attn.proj", c, c));
      } else {
        POTAMOI_ASSIGN_OR_RETURN(
            blk.mixer, LoadConv(w, b + "mixer", c, c, ie.repmixer_kernel, 1, c, Activation::kNone));
      }
      POTAMOI_ASSIGN_OR_RETURN(blk.ffn.dw,
                               LoadConv(w, b + "ffn.dw", c, c, 7, 1, c, Activation::kNone));
      POTAMOI_ASSIGN_OR_RETURN(WeightTensor w1, w.Float(b + "ffn.fc1.weight", {hidden, c, 1, 1}));
      POTAMOI_ASSIGN_OR_RETURN(WeightTensor b1, w.Float(b + "ffn.fc1.bias", {hidden}));
      POTAMOI_ASSIGN_OR_RETURN(WeightTensor w2, w.Float(b + "ffn.fc2.weight", {c, hidden, 1, 1}));
      POTAMOI_ASSIGN_OR_RETURN(WeightTensor b2, w.Float(b + "ffn.fc2.bias", {c}));
      POTAMOI_ASSIGN_OR_RETURN(
          blk.ffn.mlp, PointwiseMlp::Create(c, hidden, c, w1.data, b1.data, Activation::kGelu,
                                            w2.data, b2.data));
      st.blocks.push_back(std::move(blk));
    }
  }
  return m;
}

void FastVit::RunFfn(const ForwardContext& ctx, const Ffn& f, const Tensor& x) const {
  ArenaScope scope(ctx.arena());
  const Tensor t = ctx.Alloc(x.shape());
  f.dw.Run(ctx.op, x, t);
  f.mlp.Run(ctx.op, t, x, /*accumulate=*/true);
}

void FastVit::RunAttention(const ForwardContext& ctx, const Block& b, const Tensor& x) const {
  ArenaScope scope(ctx.arena());
  const int64_t n = x.n(), c = x.c(), tokens = x.plane();
  const Tensor qkv = ctx.Alloc({n, 3 * c, x.h(), x.w()});
  b.qkv.Run(ctx.op, x, qkv);
  const Tensor o = ctx.Alloc(x.shape());
  const int64_t qkv_stride = 3 * c * tokens;
  const float* base = qkv.data();
  MultiHeadAttention(ctx.op,
                     {.batch = n,
                      .heads = b.heads,
                      .lq = tokens,
                      .lk = tokens,
                      .head_dim = b.head_dim,
                      .scale = 1.0f / std::sqrt(static_cast<float>(b.head_dim))},
                     {base, qkv_stride, tokens, TokenLayout::kChannelMajor},
                     {base + c * tokens, qkv_stride, tokens, TokenLayout::kChannelMajor},
                     {base + 2 * c * tokens, qkv_stride, tokens, TokenLayout::kChannelMajor},
                     {o.data(), c * tokens, tokens, TokenLayout::kChannelMajor});
  b.proj.Run(ctx.op, o, x, /*accumulate=*/true);
}

std::array<Tensor, 4> FastVit::Forward(const ForwardContext& ctx, const Tensor& image) const {
  // Stage outputs first (they outlive this call); everything else in scopes.
  std::array<Shape, 4> shapes;
  Shape s = ConvOut(stem_[2], ConvOut(stem_[1], ConvOut(stem_[0], image.shape())));
  for (int i = 0; i < 4; ++i) {
    if (stages_[i].has_down) s = ConvOut(stages_[i].down_pw, ConvOut(stages_[i].down_lk, s));
    shapes[i] = s;
  }
  std::array<Tensor, 4> outs;
  for (int i = 0; i < 4; ++i) outs[i] = ctx.Alloc(shapes[i]);

  for (int i = 0; i < 4; ++i) {
    const Stage& st = stages_[i];
    ArenaScope scope(ctx.arena());
    const Tensor alt = ctx.Alloc(shapes[i]);
    // Writes into the stage's ping-pong pair: the stem's last conv (stage 0) or down.lk and
    // down.pw, then cpe, then one per RepMixer block (attention blocks work in place). The
    // first destination is chosen so that the last write lands in outs[i].
    int writes = (i == 0 ? 1 : 2) + (st.has_cpe ? 1 : 0);
    for (const Block& blk : st.blocks) writes += blk.attention ? 0 : 1;
    bool to_out = writes % 2 == 1;
    auto next = [&]() {
      const Tensor d = to_out ? outs[i] : alt;
      to_out = !to_out;
      return d;
    };
    Tensor src;
    if (i == 0) {
      ArenaScope stem_scope(ctx.arena());
      const Tensor a = ctx.Alloc(ConvOut(stem_[0], image.shape()));
      stem_[0].Run(ctx.op, image, a);
      const Tensor b = ctx.Alloc(ConvOut(stem_[1], a.shape()));
      stem_[1].Run(ctx.op, a, b);
      src = next();
      stem_[2].Run(ctx.op, b, src);
    } else {
      // down.lk keeps the stage shape (groups = C_{s-1}, 2x channels, stride 2).
      const Tensor d1 = next();
      st.down_lk.Run(ctx.op, outs[i - 1], d1);
      src = next();
      st.down_pw.Run(ctx.op, d1, src);
    }
    if (st.has_cpe) {
      const Tensor d = next();
      st.cpe.Run(ctx.op, src, d);
      src = d;
    }
    for (const Block& blk : st.blocks) {
      if (blk.attention) {
        RunAttention(ctx, blk, src);
      } else {
        const Tensor d = next();
        blk.mixer.Run(ctx.op, src, d);
        src = d;
      }
      RunFfn(ctx, blk.ffn, src);
    }
    POTAMOI_DCHECK(src.data() == outs[i].data());
    ctx.Tap(absl::StrCat("img.stage", i), outs[i]);
  }
  return outs;
}

uint64_t FastVit::Macs(int h, int w) const {
  uint64_t macs = 0;
  Shape s{1, 3, h, w};
  for (const Conv2d& c : stem_) {
    macs += c.Macs(s);
    s = ConvOut(c, s);
  }
  for (const Stage& st : stages_) {
    if (st.has_down) {
      macs += st.down_lk.Macs(s);
      s = ConvOut(st.down_lk, s);
      macs += st.down_pw.Macs(s);
    }
    if (st.has_cpe) macs += st.cpe.Macs(s);
    const uint64_t tokens = s[2] * s[3];
    for (const Block& b : st.blocks) {
      if (b.attention) {
        macs += b.qkv.Macs(s) + b.proj.Macs(s) + 2 * tokens * tokens * static_cast<uint64_t>(s[1]);
      } else {
        macs += b.mixer.Macs(s);
      }
      macs += b.ffn.dw.Macs(s) + b.ffn.mlp.Macs(tokens);
    }
  }
  return macs;
}

}  // namespace potamoi::engine
