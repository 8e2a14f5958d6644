#include "engine/model/rec_head.h"

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"

namespace potamoi::engine {

absl::StatusOr<RecHead> RecHead::Build(const ModelConfig& cfg, const WeightFile& w, int level,
                                       int in_channels) {
  const RecHeadConfig& rh = cfg.rec;
  RecHead m;
  m.level_ = level;
  m.in_ = in_channels;
  m.c2_ = rh.c2;
  m.c3_ = rh.c3;
  m.box_out_ = 4 * rh.reg_max;
  m.cls_out_ = rh.nc;
  const std::string p = absl::StrCat("rec.", level, ".");
  POTAMOI_ASSIGN_OR_RETURN(
      Conv2d box0, LoadConv(w, p + "box.0", in_channels, rh.c2, 3, 1, 1, Activation::kSilu));
  POTAMOI_ASSIGN_OR_RETURN(
      Conv2d cls0, LoadConv(w, p + "cls.0", in_channels, rh.c3, 3, 1, 1, Activation::kSilu));
  std::vector<float> wt(box0.weight().begin(), box0.weight().end()),
      bias(box0.bias().begin(), box0.bias().end());
  wt.insert(wt.end(), cls0.weight().begin(), cls0.weight().end());
  bias.insert(bias.end(), cls0.bias().begin(), cls0.bias().end());
  Conv2dParams fp = box0.params();
  fp.out_channels = rh.c2 + rh.c3;
  POTAMOI_ASSIGN_OR_RETURN(m.first_, Conv2d::Create(fp, wt, bias));
  POTAMOI_ASSIGN_OR_RETURN(m.box1_,
                           LoadConv(w, p + "box.1", rh.c2, rh.c2, 3, 1, 1, Activation::kSilu));
  POTAMOI_ASSIGN_OR_RETURN(m.box2_,
                           LoadConv(w, p + "box.2", rh.c2, m.box_out_, 1, 1, 1, Activation::kNone));
  POTAMOI_ASSIGN_OR_RETURN(m.cls1_,
                           LoadConv(w, p + "cls.1", rh.c3, rh.c3, 3, 1, 1, Activation::kSilu));
  POTAMOI_ASSIGN_OR_RETURN(m.cls2_,
                           LoadConv(w, p + "cls.2", rh.c3, m.cls_out_, 1, 1, 1, Activation::kNone));
  return m;
}

void RecHead::Forward(const ForwardContext& ctx, const Tensor& x, const Tensor& out) const {
  ArenaScope scope(ctx.arena());
  const int64_t b = x.n(), h = x.h(), w = x.w();
  const Tensor a = ctx.Alloc({b, c2_ + c3_, h, w});
  first_.Run(ctx.op, x, a);
  const Tensor t = ctx.Alloc({b, c2_ + c3_, h, w});
  box1_.Run(ctx.op, a.ChannelSlice(0, c2_), t.ChannelSlice(0, c2_));
  cls1_.Run(ctx.op, a.ChannelSlice(c2_, c2_ + c3_), t.ChannelSlice(c2_, c2_ + c3_));
  box2_.Run(ctx.op, t.ChannelSlice(0, c2_), out.ChannelSlice(0, box_out_));
  cls2_.Run(ctx.op, t.ChannelSlice(c2_, c2_ + c3_),
            out.ChannelSlice(box_out_, box_out_ + cls_out_));
  ctx.Tap(absl::StrCat("rec", level_), out);
}

uint64_t RecHead::Macs(int h, int w) const {
  const Shape x{1, in_, h, w}, s2{1, c2_, h, w}, s3{1, c3_, h, w};
  return first_.Macs(x) + box1_.Macs(s2) + box2_.Macs(s2) + cls1_.Macs(s3) + cls2_.Macs(s3);
}

}  // namespace potamoi::engine
