#include "engine/model/radar_encoder.h"

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"

namespace potamoi::engine {

absl::StatusOr<RadarEncoder> RadarEncoder::Build(const ModelConfig& cfg, const WeightFile& w) {
  const RadarEncoderConfig& rc = cfg.radar;
  RadarEncoder m;
  const int s0 = rc.stem_dims[0], s1 = rc.stem_dims[1];
  POTAMOI_ASSIGN_OR_RETURN(m.stem_[0],
                           LoadConv(w, "rad.stem.0", 3, s0, 3, 2, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.stem_[1],
                           LoadConv(w, "rad.stem.1", s0, s1, 3, 2, 1, Activation::kRelu));
  int cin = s1;
  for (int s = 0; s < 4; ++s) {
    const std::string p = absl::StrCat("rad.stages.", s, ".");
    const int c = rc.dims[s];
    POTAMOI_ASSIGN_OR_RETURN(m.stages_[s][0],
                             LoadConv(w, p + "0", cin, cin, 3, 1, 1, Activation::kRelu));
    POTAMOI_ASSIGN_OR_RETURN(m.stages_[s][1],
                             LoadConv(w, p + "1", cin, cin, 1, 1, 1, Activation::kRelu));
    POTAMOI_ASSIGN_OR_RETURN(m.stages_[s][2],
                             LoadConv(w, p + "2", cin, c, 3, rc.strides[s], 1, Activation::kRelu));
    cin = c;
  }
  return m;
}

std::array<Tensor, 4> RadarEncoder::Forward(const ForwardContext& ctx, const Tensor& rvp) const {
  std::array<Shape, 4> shapes;
  Shape s = ConvOut(stem_[1], ConvOut(stem_[0], rvp.shape()));
  const Shape stem_shape = s;
  for (int i = 0; i < 4; ++i) {
    s = ConvOut(stages_[i][2], s);
    shapes[i] = s;
  }
  std::array<Tensor, 4> outs;
  for (int i = 0; i < 4; ++i) outs[i] = ctx.Alloc(shapes[i]);
  Tensor stem;
  {
    // The stem output lives until stage 0 has read it; its own temporary goes first.
    stem = ctx.Alloc(stem_shape);
    ArenaScope scope(ctx.arena());
    const Tensor a = ctx.Alloc(ConvOut(stem_[0], rvp.shape()));
    stem_[0].Run(ctx.op, rvp, a);
    stem_[1].Run(ctx.op, a, stem);
  }
  Tensor src = stem;
  for (int i = 0; i < 4; ++i) {
    ArenaScope scope(ctx.arena());
    const Tensor a = ctx.Alloc(src.shape());
    stages_[i][0].Run(ctx.op, src, a);
    const Tensor b = ctx.Alloc(src.shape());
    stages_[i][1].Run(ctx.op, a, b);
    stages_[i][2].Run(ctx.op, b, outs[i]);
    src = outs[i];
    ctx.Tap(absl::StrCat("rad.stage", i), outs[i]);
  }
  return outs;
}

uint64_t RadarEncoder::Macs(int h, int w) const {
  uint64_t macs = 0;
  Shape s{1, 3, h, w};
  for (const Conv2d& c : stem_) {
    macs += c.Macs(s);
    s = ConvOut(c, s);
  }
  for (const auto& st : stages_)
    for (const Conv2d& c : st) {
      macs += c.Macs(s);
      s = ConvOut(c, s);
    }
  return macs;
}

}  // namespace potamoi::engine
