#include "engine/model/res_head.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"
#include "engine/ops/adaptive_avg_pool.h"
#include "engine/ops/channel_stats.h"
#include "engine/ops/elementwise.h"
#include "engine/ops/resize_bilinear.h"

namespace potamoi::engine {

absl::StatusOr<ResHead> ResHead::Build(const ModelConfig& cfg, const WeightFile& w,
                                       const std::array<int, 4>& pan_channels) {
  const ResHeadConfig& rh = cfg.res;
  ResHead m;
  m.cm_ = rh.cm_out_ch;
  m.bins_ = rh.cm_bins;
  for (size_t k = 0; k < rh.cm_bins.size(); ++k) {
    POTAMOI_ASSIGN_OR_RETURN(
        Conv2d c, LoadConv(w, absl::StrCat("res.sppm.bins.", k), pan_channels[2], rh.cm_out_ch, 1,
                           1, 1, Activation::kRelu));
    m.bin_convs_.push_back(std::move(c));
  }
  POTAMOI_ASSIGN_OR_RETURN(m.sppm_out_, LoadConv(w, "res.sppm.out", rh.cm_out_ch, rh.cm_out_ch, 3,
                                                 1, 1, Activation::kRelu));
  const auto& arm = rh.arm_out_chs;
  for (int a = 0; a < 3; ++a) {
    const int cx = pan_channels[a], cy = a == 2 ? rh.cm_out_ch : arm[a + 1], cout = arm[a];
    const std::string p = absl::StrCat("res.arm.", a, ".");
    Arm& r = m.arms_[a];
    POTAMOI_ASSIGN_OR_RETURN(r.conv_x,
                             LoadConv(w, p + "conv_x", cx, cy, 3, 1, 1, Activation::kRelu));
    POTAMOI_ASSIGN_OR_RETURN(r.att0, LoadConv(w, p + "att_0", 4, 2, 3, 1, 1, Activation::kRelu));
    POTAMOI_ASSIGN_OR_RETURN(r.att1, LoadConv(w, p + "att_1", 2, 1, 3, 1, 1, Activation::kSigmoid));
    POTAMOI_ASSIGN_OR_RETURN(r.conv_out,
                             LoadConv(w, p + "conv_out", cy, cout, 3, 1, 1, Activation::kRelu));
  }
  POTAMOI_ASSIGN_OR_RETURN(
      m.head_conv_,
      LoadConv(w, "res.head.conv", arm[0], rh.seg_head_inter_chs[0], 3, 1, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.head_cls_, LoadConv(w, "res.head.cls", rh.seg_head_inter_chs[0],
                                                 rh.num_classes, 1, 1, 1, Activation::kNone));
  return m;
}

void ResHead::Forward(const ForwardContext& ctx, const Tensor& p2, const Tensor& p3,
                      const Tensor& p4, const Tensor& seg) const {
  ArenaScope scope(ctx.arena());
  const int64_t b = p4.n();
  // SPPM.
  Tensor y = ctx.Alloc({b, cm_, p4.h(), p4.w()});
  {
    ArenaScope s(ctx.arena());
    const Tensor acc = ctx.Alloc({b, cm_, p4.h(), p4.w()});
    std::fill(acc.data(), acc.data() + acc.numel(), 0.0f);
    for (size_t k = 0; k < bins_.size(); ++k) {
      ArenaScope sk(ctx.arena());
      const Tensor pooled = ctx.Alloc({b, p4.c(), bins_[k], bins_[k]});
      AdaptiveAvgPool2d(ctx.op, p4, pooled);
      const Tensor conv = ctx.Alloc({b, cm_, bins_[k], bins_[k]});
      bin_convs_[k].Run(ctx.op, pooled, conv);
      ResizeBilinear(ctx.op, conv, acc, /*accumulate=*/true);
    }
    sppm_out_.Run(ctx.op, acc, y);
  }
  ctx.Tap("res.sppm", y);
  // UAFM arms, deepest first. Each arm's output is allocated below the arm's temporaries;
  // the previous y stays allocated (small) until the head returns.
  const Tensor* xs[3] = {&p2, &p3, &p4};
  for (int a = 2; a >= 0; --a) {
    const Arm& arm = arms_[a];
    const Tensor& x = *xs[a];
    const Tensor out = ctx.Alloc({b, arm.conv_out.params().out_channels, x.h(), x.w()});
    {
      ArenaScope s(ctx.arena());
      const Tensor xp = ctx.Alloc(ConvOut(arm.conv_x, x.shape()));
      arm.conv_x.Run(ctx.op, x, xp);
      Tensor yp = y;
      if (y.h() != xp.h() || y.w() != xp.w()) {
        yp = ctx.Alloc({b, y.c(), xp.h(), xp.w()});
        ResizeBilinear(ctx.op, y, yp);
      }
      const Tensor stats = ctx.Alloc({b, 4, xp.h(), xp.w()});
      ChannelMeanMax(ctx.op, xp, stats, 0);
      ChannelMeanMax(ctx.op, yp, stats, 2);
      const Tensor att = ctx.Alloc({b, 2, xp.h(), xp.w()});
      arm.att0.Run(ctx.op, stats, att);
      const Tensor alpha = ctx.Alloc({b, 1, xp.h(), xp.w()});
      arm.att1.Run(ctx.op, att, alpha);  // sigmoid fused
      Blend(ctx.op, xp, yp, alpha, xp);
      arm.conv_out.Run(ctx.op, xp, out);
    }
    y = out;
    ctx.Tap(absl::StrCat("res.arm", a), y);
  }
  const Tensor mid = ctx.Alloc(ConvOut(head_conv_, y.shape()));
  head_conv_.Run(ctx.op, y, mid);
  const Tensor seg8 = ctx.Alloc(ConvOut(head_cls_, mid.shape()));
  head_cls_.Run(ctx.op, mid, seg8);
  ctx.Tap("res.seg8", seg8);
  ResizeBilinear(ctx.op, seg8, seg);
}

uint64_t ResHead::Macs(int h2, int w2) const {
  const int h4 = h2 / 4, w4 = w2 / 4;
  uint64_t macs = 0;
  for (size_t k = 0; k < bins_.size(); ++k)
    macs += bin_convs_[k].Macs({1, bin_convs_[k].params().in_channels, bins_[k], bins_[k]});
  macs += sppm_out_.Macs({1, cm_, h4, w4});
  for (int a = 0; a < 3; ++a) {
    const Arm& arm = arms_[a];
    const Shape s{1, arm.conv_x.params().in_channels, h2 >> a, w2 >> a};
    const Shape sy{1, arm.conv_x.params().out_channels, h2 >> a, w2 >> a};
    macs += arm.conv_x.Macs(s) + arm.att0.Macs({1, 4, s[2], s[3]}) +
            arm.att1.Macs({1, 2, s[2], s[3]}) + arm.conv_out.Macs(sy);
  }
  const Shape y0{1, arms_[0].conv_out.params().out_channels, h2, w2};
  macs += head_conv_.Macs(y0) + head_cls_.Macs({1, head_conv_.params().out_channels, h2, w2});
  return macs;
}

}  // namespace potamoi::engine
