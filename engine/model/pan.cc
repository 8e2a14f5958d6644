#include "engine/model/pan.h"

#include <cstring>

#include "absl/strings/str_cat.h"
#include "engine/base/status_macros.h"

namespace potamoi::engine {
namespace {

absl::StatusOr<std::vector<Conv2d>> LoadRep(const WeightFile& w, const std::string& name, int cin,
                                            int cout, int n) {
  std::vector<Conv2d> rep;
  for (int j = 0; j < n; ++j) {
    POTAMOI_ASSIGN_OR_RETURN(Conv2d c, LoadConv(w, absl::StrCat(name, ".", j), j == 0 ? cin : cout,
                                                cout, 3, 1, 1, Activation::kRelu));
    rep.push_back(std::move(c));
  }
  return rep;
}

// Copies x into channels [c0, c0 + x.c()) of y.
void CopyIntoSlice(const Tensor& x, const Tensor& y, int64_t c0) {
  for (int64_t b = 0; b < x.n(); ++b)
    std::memcpy(y.sample_data(b) + c0 * y.plane(), x.sample_data(b),
                x.sample_numel() * sizeof(float));
}

}  // namespace

absl::StatusOr<Pan> Pan::Build(const ModelConfig& cfg, const WeightFile& w) {
  const auto& d = cfg.image.dims;
  const PanConfig& p = cfg.pan;
  const int n = p.repblock_n;
  Pan m;
  m.cfg_ = p;
  POTAMOI_ASSIGN_OR_RETURN(m.r4_, LoadConv(w, "pan.r4", d[3], p.r4, 1, 1, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.up4_, LoadConvTranspose(w, "pan.up4", p.r4, p.r4, 2));
  POTAMOI_ASSIGN_OR_RETURN(m.n3_, LoadRep(w, "pan.n3", p.r4 + d[2], p.n3, n));
  POTAMOI_ASSIGN_OR_RETURN(m.r3_, LoadConv(w, "pan.r3", p.n3, p.r3, 1, 1, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.up3_, LoadConvTranspose(w, "pan.up3", p.r3, p.r3, 2));
  POTAMOI_ASSIGN_OR_RETURN(m.p2_, LoadRep(w, "pan.p2", p.r3 + d[1], p.p2, n));
  POTAMOI_ASSIGN_OR_RETURN(m.down2_,
                           LoadConv(w, "pan.down2", p.p2, p.down2, 3, 2, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.p3_, LoadRep(w, "pan.p3", p.down2 + p.r3, p.p3, n));
  POTAMOI_ASSIGN_OR_RETURN(m.down3_,
                           LoadConv(w, "pan.down3", p.p3, p.down3, 3, 2, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.p4_, LoadRep(w, "pan.p4", p.down3 + p.r4, p.p4, n));
  POTAMOI_ASSIGN_OR_RETURN(m.down4_,
                           LoadConv(w, "pan.down4", p.p4, p.down4, 3, 2, 1, Activation::kRelu));
  POTAMOI_ASSIGN_OR_RETURN(m.p5_, LoadRep(w, "pan.p5", p.down4, p.p5, n));
  return m;
}

void Pan::RunRep(const ForwardContext& ctx, const std::vector<Conv2d>& rep, const Tensor& x,
                 const Tensor& y) const {
  ArenaScope scope(ctx.arena());
  Tensor src = x;
  for (size_t j = 0; j < rep.size(); ++j) {
    const Tensor dst = j + 1 == rep.size() ? y : ctx.Alloc(ConvOut(rep[j], src.shape()));
    rep[j].Run(ctx.op, src, dst);
    src = dst;
  }
}

std::array<Tensor, 4> Pan::Forward(const ForwardContext& ctx, const Tensor& t2, const Tensor& t3,
                                   const Tensor& t4) const {
  const int64_t b = t2.n();
  const int64_t h2 = t2.h(), w2 = t2.w(), h3 = t3.h(), w3 = t3.w(), h4 = t4.h(), w4 = t4.w();
  const auto& p = cfg_;
  std::array<Tensor, 4> outs;
  outs[0] = ctx.Alloc({b, p.p2, h2, w2});
  outs[1] = ctx.Alloc({b, p.p3, h3, w3});
  outs[2] = ctx.Alloc({b, p.p4, h4, w4});
  Shape s5 = ConvOut(down4_, outs[2].shape());
  s5[1] = p.p5;
  outs[3] = ctx.Alloc(s5);
  ArenaScope scope(ctx.arena());
  // cat4 = [D3 | R4] feeds P4; R4 is written into its slice and read from there.
  const Tensor cat4 = ctx.Alloc({b, p.down3 + p.r4, h4, w4});
  const Tensor r4 = cat4.ChannelSlice(p.down3, p.down3 + p.r4);
  r4_.Run(ctx.op, t4, r4);
  // cat3 = [D2 | R3] feeds P3.
  const Tensor cat3 = ctx.Alloc({b, p.down2 + p.r3, h3, w3});
  const Tensor r3 = cat3.ChannelSlice(p.down2, p.down2 + p.r3);
  {
    ArenaScope s(ctx.arena());
    const Tensor catn = ctx.Alloc({b, p.r4 + t3.c(), h3, w3});  // [U4 | T3]
    up4_.Run(ctx.op, r4, catn.ChannelSlice(0, p.r4));
    CopyIntoSlice(t3, catn, p.r4);
    const Tensor n3 = ctx.Alloc({b, p.n3, h3, w3});
    RunRep(ctx, n3_, catn, n3);
    r3_.Run(ctx.op, n3, r3);
  }
  {
    ArenaScope s(ctx.arena());
    const Tensor catp = ctx.Alloc({b, p.r3 + t2.c(), h2, w2});  // [U3 | T2]
    up3_.Run(ctx.op, r3, catp.ChannelSlice(0, p.r3));
    CopyIntoSlice(t2, catp, p.r3);
    RunRep(ctx, p2_, catp, outs[0]);
  }
  ctx.Tap("pan.p2", outs[0]);
  down2_.Run(ctx.op, outs[0], cat3.ChannelSlice(0, p.down2));
  RunRep(ctx, p3_, cat3, outs[1]);
  ctx.Tap("pan.p3", outs[1]);
  down3_.Run(ctx.op, outs[1], cat4.ChannelSlice(0, p.down3));
  RunRep(ctx, p4_, cat4, outs[2]);
  ctx.Tap("pan.p4", outs[2]);
  {
    ArenaScope s(ctx.arena());
    const Tensor d4 = ctx.Alloc(ConvOut(down4_, outs[2].shape()));
    down4_.Run(ctx.op, outs[2], d4);
    RunRep(ctx, p5_, d4, outs[3]);
  }
  ctx.Tap("pan.p5", outs[3]);
  return outs;
}

uint64_t Pan::RepMacs(const std::vector<Conv2d>& rep, Shape s) {
  uint64_t macs = 0;
  for (const Conv2d& c : rep) {
    macs += c.Macs(s);
    s = ConvOut(c, s);
  }
  return macs;
}

uint64_t Pan::Macs(int h2, int w2) const {
  const auto& p = cfg_;
  const int h3 = h2 / 2, w3 = w2 / 2, h4 = h3 / 2, w4 = w3 / 2;
  const Shape t4{1, r4_.params().in_channels, h4, w4};
  uint64_t macs = r4_.Macs(t4) + up4_.Macs({1, p.r4, h4, w4});
  macs += RepMacs(n3_, {1, n3_[0].params().in_channels, h3, w3});
  macs += r3_.Macs({1, p.n3, h3, w3}) + up3_.Macs({1, p.r3, h3, w3});
  macs += RepMacs(p2_, {1, p2_[0].params().in_channels, h2, w2});
  macs += down2_.Macs({1, p.p2, h2, w2}) + RepMacs(p3_, {1, p.down2 + p.r3, h3, w3});
  macs += down3_.Macs({1, p.p3, h3, w3}) + RepMacs(p4_, {1, p.down3 + p.r4, h4, w4});
  const Shape d4 = ConvOut(down4_, {1, p.p4, h4, w4});
  macs += down4_.Macs({1, p.p4, h4, w4}) + RepMacs(p5_, d4);
  return macs;
}

}  // namespace potamoi::engine
