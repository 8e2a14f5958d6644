#include "engine/model/arw.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"
#include "engine/ops/elementwise.h"

namespace potamoi::engine {

absl::StatusOr<Arw> Arw::Build(const WeightFile& w, int stage, int channels, bool scaled_softmax) {
  Arw m;
  m.stage_ = stage;
  m.channels_ = channels;
  m.channel_gain_ = scaled_softmax ? channels : 1;
  const std::string p = absl::StrCat("arw.", stage, ".");
  POTAMOI_ASSIGN_OR_RETURN(m.proj_,
                           LoadConv(w, p + "proj", channels, channels, 1, 1, 1, Activation::kGelu));
  POTAMOI_ASSIGN_OR_RETURN(m.spatial_,
                           LoadConv(w, p + "spatial", channels, 1, 1, 1, 1, Activation::kGelu));
  return m;
}

void Arw::ForwardAdd(const ForwardContext& ctx, const Tensor& radar, const Tensor& fused) const {
  ArenaScope scope(ctx.arena());
  const int64_t n = radar.n(), c = radar.c(), hw = radar.plane();
  const Tensor h = ctx.Alloc(radar.shape());
  proj_.Run(ctx.op, radar, h);
  // Channel weights: softmax over C of the spatial means (small: B x C).
  float* w_ca = ctx.arena().AllocFloats(n * c);
  for (int64_t b = 0; b < n; ++b) {
    float* wb = w_ca + b * c;
    float mx = -INFINITY;
    for (int64_t ch = 0; ch < c; ++ch) {
      const float* plane = h.data() + (b * c + ch) * hw;
      double sum = 0;
      for (int64_t i = 0; i < hw; ++i) sum += plane[i];
      wb[ch] = static_cast<float>(sum / hw);
      mx = std::max(mx, wb[ch]);
    }
    double total = 0;
    for (int64_t ch = 0; ch < c; ++ch) total += (wb[ch] = std::exp(wb[ch] - mx));
    const double scale = channel_gain_ / total;
    for (int64_t ch = 0; ch < c; ++ch) wb[ch] = static_cast<float>(wb[ch] * scale);
  }
  MulChannel(ctx.op, h, w_ca, h);  // h is now F_R^CW
  const Tensor w_sa = ctx.Alloc({n, 1, radar.h(), radar.w()});
  spatial_.Run(ctx.op, h, w_sa);
  MulSpatial(ctx.op, h, w_sa, h);  // ARW output
  ctx.Tap(absl::StrCat("rad.arw", stage_), h);
  Add(ctx.op, fused, h, fused);
}

uint64_t Arw::Macs(int h, int w) const {
  const Shape s{1, channels_, h, w};
  return proj_.Macs(s) + spatial_.Macs(s);
}

}  // namespace potamoi::engine
