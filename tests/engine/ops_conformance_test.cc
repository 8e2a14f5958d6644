// Op conformance: every optimised op against its naive version in engine/ops/reference,
// over odd shapes (1, 7, 13, 127, non-multiples of the SIMD width), fixed seeds, with 1 and
// 3 threads. Error metric: max |got - want| / max(1, max |want|) per case (tolerances per op).
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "engine/ops/activation.h"
#include "engine/ops/adaptive_avg_pool.h"
#include "engine/ops/attention.h"
#include "engine/ops/channel_stats.h"
#include "engine/ops/concat.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/conv_transpose.h"
#include "engine/ops/elementwise.h"
#include "engine/ops/gemm.h"
#include "engine/ops/layer_norm.h"
#include "engine/ops/linear.h"
#include "engine/ops/pointwise_mlp.h"
#include "engine/ops/reference/reference.h"
#include "engine/ops/resize_bilinear.h"
#include "engine/ops/softmax.h"
#include "gtest/gtest.h"

namespace potamoi::engine {
namespace {

using Vec = std::vector<float>;

Vec Random(size_t n, uint32_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  Vec v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

double RelErr(const Vec& got, const Vec& want) {
  EXPECT_EQ(got.size(), want.size());
  double max_abs = 1.0, err = 0.0;
  for (float w : want) max_abs = std::max(max_abs, static_cast<double>(std::fabs(w)));
  for (size_t i = 0; i < std::min(got.size(), want.size()); ++i) {
    const double d = std::fabs(static_cast<double>(got[i]) - want[i]);
    if (!(d <= err)) err = std::isnan(d) ? INFINITY : d;
  }
  return err / max_abs;
}

// Runs with a 1-thread and a 3-thread pool.
class Ops : public ::testing::TestWithParam<int> {
 protected:
  Ops() : pool_(GetParam()) { ctx_ = {&pool_, &arena_}; }
  ThreadPool pool_;
  Arena arena_;
  OpContext ctx_;
};

INSTANTIATE_TEST_SUITE_P(Threads, Ops, ::testing::Values(1, 3));

TEST_P(Ops, Activations) {
  for (Activation act :
       {Activation::kNone, Activation::kRelu, Activation::kGelu, Activation::kGeluTanh,
        Activation::kSilu, Activation::kSigmoid, Activation::kTanh}) {
    for (int n : {1, 7, 13, 127, 40000}) {
      Vec x = Random(n, 1, -12, 12);
      Vec want(n);
      for (int i = 0; i < n; ++i) want[i] = reference::Activate(act, x[i]);
      Tensor t(x.data(), {n});
      ApplyActivation(ctx_, act, t);
      EXPECT_LT(RelErr(x, want), 2e-6) << ActivationName(act) << " n=" << n;
    }
  }
}

struct ConvCase {
  int n, cin, h, w, cout, k, stride, pad, groups;
  Activation act;
};

TEST_P(Ops, Conv2dMatchesReference) {
  const std::vector<ConvCase> cases = {
      {1, 3, 13, 13, 7, 3, 2, 1, 1, Activation::kGelu},    // stem-like, im2col stride 2
      {2, 7, 13, 7, 13, 1, 1, 0, 1, Activation::kRelu},    // pointwise
      {1, 13, 9, 11, 127, 1, 1, 0, 1, Activation::kNone},  // pointwise, wide
      {1, 127, 7, 7, 13, 1, 1, 0, 1, Activation::kSilu},   // pointwise, deep
      {2, 5, 11, 13, 7, 3, 1, 1, 1, Activation::kSilu},    // 3x3 s1
      {1, 7, 13, 13, 7, 7, 1, 3, 7, Activation::kNone},    // depthwise 7x7
      {2, 13, 7, 9, 13, 3, 1, 1, 13, Activation::kGelu},   // depthwise 3x3
      {1, 7, 13, 13, 7, 3, 2, 1, 7, Activation::kGelu},    // depthwise stride 2
      {1, 6, 13, 13, 12, 7, 2, 3, 6, Activation::kNone},   // PatchEmbed: groups=in, 2 outputs each
      {1, 12, 9, 9, 8, 3, 1, 1, 4, Activation::kRelu},     // grouped (3 in / group)
      {1, 4, 1, 1, 7, 3, 1, 1, 1, Activation::kRelu},      // 1x1 input, 3x3 kernel
      {1, 7, 13, 13, 7, 5, 1, 2, 7, Activation::kNone},    // depthwise 5x5
      {1, 3, 8, 8, 5, 1, 2, 0, 1, Activation::kNone},      // 1x1 stride 2 (im2col path)
      {3, 16, 7, 7, 33, 3, 2, 1, 1, Activation::kRelu},    // odd output, batch 3
  };
  for (const auto& c : cases) {
    for (bool with_bias : {true, false}) {
      const int cin_g = c.cin / c.groups;
      Vec x = Random(static_cast<size_t>(c.n) * c.cin * c.h * c.w, 2);
      Vec wt = Random(static_cast<size_t>(c.cout) * cin_g * c.k * c.k, 3, -0.5f, 0.5f);
      Vec b = with_bias ? Random(c.cout, 4) : Vec{};
      auto conv = Conv2d::Create({.in_channels = c.cin,
                                  .out_channels = c.cout,
                                  .kernel_h = c.k,
                                  .kernel_w = c.k,
                                  .stride_h = c.stride,
                                  .stride_w = c.stride,
                                  .pad_h = c.pad,
                                  .pad_w = c.pad,
                                  .groups = c.groups,
                                  .act = c.act},
                                 wt, b);
      ASSERT_TRUE(conv.ok()) << conv.status();
      Tensor xt(x.data(), {c.n, c.cin, c.h, c.w});
      ASSERT_TRUE(conv->CheckInput(xt.shape()).ok());
      const Shape os = conv->OutputShape(xt.shape());
      Vec y(os.numel(), 123.0f);
      conv->Run(ctx_, xt, Tensor(y.data(), os));
      const Vec want = reference::Conv2d(x, c.n, c.cin, c.h, c.w, wt, b, c.cout, c.k, c.k, c.stride,
                                         c.stride, c.pad, c.pad, c.groups, c.act);
      EXPECT_LT(RelErr(y, want), 1e-5)
          << "conv " << c.cin << "->" << c.cout << " k" << c.k << " s" << c.stride << " g"
          << c.groups << " " << c.h << "x" << c.w << " bias " << with_bias;
      if (c.act == Activation::kNone) {  // accumulate: y += conv(x) + b
        Vec acc = Random(os.numel(), 5);
        Vec expect = acc;
        for (size_t i = 0; i < expect.size(); ++i) expect[i] += want[i];
        conv->Run(ctx_, xt, Tensor(acc.data(), os), /*accumulate=*/true);
        EXPECT_LT(RelErr(acc, expect), 1e-5) << "accumulate conv k" << c.k << " g" << c.groups;
      }
    }
  }
}

TEST_P(Ops, Conv2dRejectsBadShapes) {
  Vec w(7 * 3 * 9);
  EXPECT_FALSE(Conv2d::Create({.in_channels = 3, .out_channels = 7, .kernel_h = 3, .kernel_w = 3},
                              Vec(10), {})
                   .ok());
  EXPECT_FALSE(
      Conv2d::Create(
          {.in_channels = 3, .out_channels = 7, .kernel_h = 3, .kernel_w = 3, .groups = 2}, w, {})
          .ok());
  auto conv =
      Conv2d::Create({.in_channels = 3, .out_channels = 7, .kernel_h = 3, .kernel_w = 3}, w, {});
  ASSERT_TRUE(conv.ok());
  EXPECT_EQ(conv->CheckInput({1, 4, 8, 8}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(conv->CheckInput({1, 3, 2, 2}).code(), absl::StatusCode::kInvalidArgument);
}

TEST_P(Ops, ConvTransposeMatchesReference) {
  for (auto [n, cin, h, w, cout] : std::vector<std::array<int, 5>>{
           {1, 7, 5, 3, 13}, {2, 13, 7, 7, 7}, {1, 1, 1, 1, 1}, {1, 32, 10, 10, 32}}) {
    Vec x = Random(static_cast<size_t>(n) * cin * h * w, 6);
    Vec wt = Random(static_cast<size_t>(cin) * cout * 4, 7);
    Vec b = Random(cout, 8);
    auto ct = ConvTranspose2d::Create(cin, cout, 2, wt, b);
    ASSERT_TRUE(ct.ok());
    Tensor xt(x.data(), {n, cin, h, w});
    Vec y(ct->OutputShape(xt.shape()).numel());
    ct->Run(ctx_, xt, Tensor(y.data(), ct->OutputShape(xt.shape())));
    EXPECT_LT(RelErr(y, reference::ConvTranspose2d(x, n, cin, h, w, wt, b, cout, 2)), 1e-5)
        << cin << "->" << cout;
  }
}

TEST_P(Ops, LinearMatchesReference) {
  for (auto [rows, in, out] :
       std::vector<std::array<int, 3>>{{1, 7, 13}, {13, 127, 7}, {127, 13, 129}, {50, 64, 256}}) {
    for (Activation act : {Activation::kNone, Activation::kGeluTanh}) {
      Vec x = Random(static_cast<size_t>(rows) * in, 9);
      Vec wt = Random(static_cast<size_t>(in) * out, 10);
      Vec b = Random(out, 11);
      auto lin = Linear::Create(in, out, wt, b, act);
      ASSERT_TRUE(lin.ok());
      Vec y(static_cast<size_t>(rows) * out);
      lin->Run(ctx_, Tensor(x.data(), {rows, in}), Tensor(y.data(), {rows, out}));
      EXPECT_LT(RelErr(y, reference::Linear(x, rows, in, wt, b, out, act)), 1e-5)
          << rows << "x" << in << "->" << out;
    }
  }
}

TEST_P(Ops, LinearStackAndAccumulate) {
  const int rows = 13, in = 7, out = 5;
  Vec w1 = Random(in * out, 1), w2 = Random(in * out, 2), b1 = Random(out, 3), b2 = Random(out, 4);
  auto l1 = Linear::Create(in, out, w1, b1), l2 = Linear::Create(in, out, w2, b2);
  ASSERT_TRUE(l1.ok() && l2.ok());
  const Linear* parts[] = {&*l1, &*l2};
  auto stacked = Linear::Stack(parts);
  ASSERT_TRUE(stacked.ok());
  Vec x = Random(rows * in, 5), y(rows * 2 * out);
  stacked->Run(ctx_, Tensor(x.data(), {rows, in}), Tensor(y.data(), {rows, 2 * out}));
  const Vec r1 = reference::Linear(x, rows, in, w1, b1, out, Activation::kNone);
  const Vec r2 = reference::Linear(x, rows, in, w2, b2, out, Activation::kNone);
  for (int r = 0; r < rows; ++r)
    for (int o = 0; o < out; ++o) {
      EXPECT_NEAR(y[r * 2 * out + o], r1[r * out + o], 1e-5) << r << "," << o;
      EXPECT_NEAR(y[r * 2 * out + out + o], r2[r * out + o], 1e-5) << r << "," << o;
    }
  Vec acc = Random(rows * out, 6), expect = acc;
  for (size_t i = 0; i < acc.size(); ++i) expect[i] += r1[i];
  l1->Run(ctx_, Tensor(x.data(), {rows, in}), Tensor(acc.data(), {rows, out}), true);
  EXPECT_LT(RelErr(acc, expect), 1e-5);
}

TEST_P(Ops, LayerNormMatchesReference) {
  for (auto [rows, dim] :
       std::vector<std::array<int, 2>>{{1, 7}, {13, 127}, {127, 13}, {50, 768}}) {
    Vec x = Random(static_cast<size_t>(rows) * dim, 12, -3, 5);
    Vec g = Random(dim, 13), b = Random(dim, 14);
    auto ln = LayerNorm::Create(dim, 1e-12f, g, b);
    ASSERT_TRUE(ln.ok());
    Vec y(x.size());
    ln->Run(ctx_, rows, x.data(), y.data());
    EXPECT_LT(RelErr(y, reference::LayerNorm(x, rows, dim, g, b, 1e-12f)), 1e-5)
        << rows << "x" << dim;
  }
}

TEST_P(Ops, SoftmaxMatchesReference) {
  for (auto [rows, cols] : std::vector<std::array<int, 2>>{{1, 1}, {7, 13}, {13, 127}, {3, 50}}) {
    Vec x = Random(static_cast<size_t>(rows) * cols, 15, -20, 20);
    std::vector<uint8_t> mask(cols, 1);
    for (int j = 0; j < cols; j += 3) mask[j] = j == 0 ? 1 : 0;
    for (bool masked : {false, true}) {
      Vec y = x;
      for (int r = 0; r < rows; ++r)
        SoftmaxRows(y.data() + r * cols, 1, cols, 0.3f, masked ? mask.data() : nullptr);
      EXPECT_LT(RelErr(y, reference::Softmax(x, rows, cols, 0.3f,
                                             masked ? mask : std::vector<uint8_t>{})),
                1e-6)
          << rows << "x" << cols << " masked " << masked;
    }
  }
}

// Copies token-major [b, l, d] into the requested layout and returns the operand.
Vec ToLayout(const Vec& tok, int b, int l, int d, TokenLayout layout) {
  if (layout == TokenLayout::kTokenMajor) return tok;
  Vec out(tok.size());
  for (int s = 0; s < b; ++s)
    for (int t = 0; t < l; ++t)
      for (int e = 0; e < d; ++e)
        out[(static_cast<size_t>(s) * d + e) * l + t] =
            tok[(static_cast<size_t>(s) * l + t) * d + e];
  return out;
}

TEST_P(Ops, AttentionMatchesReferenceInEveryLayout) {
  struct Case {
    int b, heads, lq, lk, dh;
    bool masked;
  };
  for (const Case& c : std::vector<Case>{{1, 1, 1, 1, 7, false},
                                         {2, 3, 13, 7, 5, true},
                                         {1, 2, 127, 13, 16, true},
                                         {2, 4, 49, 50, 8, true},
                                         {1, 2, 400, 49, 32, false},
                                         {3, 1, 7, 127, 13, true}}) {
    const int d = c.heads * c.dh;
    Vec q = Random(static_cast<size_t>(c.b) * c.lq * d, 16),
        k = Random(static_cast<size_t>(c.b) * c.lk * d, 17),
        v = Random(static_cast<size_t>(c.b) * c.lk * d, 18);
    std::vector<uint8_t> mask;
    if (c.masked) {
      mask.assign(static_cast<size_t>(c.b) * c.lk, 1);
      for (int s = 0; s < c.b; ++s)
        for (int j = c.lk - s - 1; j < c.lk && j > 0; ++j)
          mask[static_cast<size_t>(s) * c.lk + j] = 0;
    }
    const float scale = 1.0f / std::sqrt(static_cast<float>(c.dh));
    const Vec want = reference::Attention(q, k, v, c.b, c.heads, c.lq, c.lk, c.dh, scale, mask);
    for (TokenLayout ql : {TokenLayout::kTokenMajor, TokenLayout::kChannelMajor})
      for (TokenLayout kl : {TokenLayout::kTokenMajor, TokenLayout::kChannelMajor})
        for (TokenLayout ol : {TokenLayout::kTokenMajor, TokenLayout::kChannelMajor}) {
          const Vec qx = ToLayout(q, c.b, c.lq, d, ql), kx = ToLayout(k, c.b, c.lk, d, kl),
                    vx = ToLayout(v, c.b, c.lk, d, kl);
          auto ld = [&](TokenLayout l, int len) { return l == TokenLayout::kTokenMajor ? d : len; };
          Vec o(static_cast<size_t>(c.b) * c.lq * d);
          MultiHeadAttention(ctx_,
                             {.batch = c.b,
                              .heads = c.heads,
                              .lq = c.lq,
                              .lk = c.lk,
                              .head_dim = c.dh,
                              .scale = scale,
                              .mask = mask.empty() ? nullptr : mask.data(),
                              .mask_stride = c.lk},
                             {qx.data(), static_cast<int64_t>(c.lq) * d, ld(ql, c.lq), ql},
                             {kx.data(), static_cast<int64_t>(c.lk) * d, ld(kl, c.lk), kl},
                             {vx.data(), static_cast<int64_t>(c.lk) * d, ld(kl, c.lk), kl},
                             {o.data(), static_cast<int64_t>(c.lq) * d, ld(ol, c.lq), ol});
          // Back to token-major for the comparison.
          Vec got = o;
          if (ol == TokenLayout::kChannelMajor)
            for (int s = 0; s < c.b; ++s)
              for (int t = 0; t < c.lq; ++t)
                for (int e = 0; e < d; ++e)
                  got[(static_cast<size_t>(s) * c.lq + t) * d + e] =
                      o[(static_cast<size_t>(s) * d + e) * c.lq + t];
          EXPECT_LT(RelErr(got, want), 1e-5)
              << "b" << c.b << " h" << c.heads << " lq" << c.lq << " lk" << c.lk << " layouts "
              << int(ql) << int(kl) << int(ol);
        }
  }
}

TEST_P(Ops, AdaptiveAvgPoolMatchesReference) {
  for (auto [n, c, h, w, oh, ow] : std::vector<std::array<int, 6>>{{1, 3, 13, 13, 7, 7},
                                                                   {2, 5, 20, 20, 7, 7},
                                                                   {1, 7, 10, 10, 4, 4},
                                                                   {1, 1, 127, 13, 1, 1},
                                                                   {1, 2, 5, 7, 7, 7},
                                                                   {1, 3, 80, 80, 7, 7}}) {
    Vec x = Random(static_cast<size_t>(n) * c * h * w, 19);
    Vec y(static_cast<size_t>(n) * c * oh * ow);
    AdaptiveAvgPool2d(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(y.data(), {n, c, oh, ow}));
    EXPECT_LT(RelErr(y, reference::AdaptiveAvgPool2d(x, n, c, h, w, oh, ow)), 1e-6)
        << h << "x" << w << "->" << oh;
  }
}

TEST_P(Ops, ResizeBilinearMatchesReference) {
  for (auto [n, c, h, w, oh, ow] : std::vector<std::array<int, 6>>{{1, 3, 1, 1, 20, 20},
                                                                   {2, 5, 2, 2, 20, 20},
                                                                   {1, 7, 4, 4, 13, 13},
                                                                   {1, 2, 32, 32, 128, 128},
                                                                   {1, 3, 13, 7, 7, 13},
                                                                   {1, 1, 40, 40, 20, 20}}) {
    Vec x = Random(static_cast<size_t>(n) * c * h * w, 20);
    Vec y(static_cast<size_t>(n) * c * oh * ow);
    ResizeBilinear(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(y.data(), {n, c, oh, ow}));
    const Vec want = reference::ResizeBilinear(x, n, c, h, w, oh, ow);
    EXPECT_LT(RelErr(y, want), 1e-6) << h << "x" << w << "->" << oh << "x" << ow;
    Vec acc(y.size(), 1.0f), expect = want;
    for (auto& e : expect) e += 1.0f;
    ResizeBilinear(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(acc.data(), {n, c, oh, ow}), true);
    EXPECT_LT(RelErr(acc, expect), 1e-6);
  }
}

TEST_P(Ops, ChannelMeanMaxAndConcat) {
  const int n = 2, c = 13, h = 7, w = 9;
  Vec x = Random(static_cast<size_t>(n) * c * h * w, 21);
  Vec y(static_cast<size_t>(n) * 4 * h * w, 0.0f);
  ChannelMeanMax(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(y.data(), {n, 4, h, w}), 2);
  const Vec want = reference::ChannelMeanMax(x, n, c, h, w);
  for (int b = 0; b < n; ++b)
    for (int k = 0; k < 2; ++k)
      for (int p = 0; p < h * w; ++p)
        EXPECT_NEAR(y[((b * 4) + 2 + k) * h * w + p], want[((b * 2) + k) * h * w + p], 1e-6)
            << b << " " << k << " " << p;
  Vec a = Random(n * 3 * h * w, 22), bb = Random(n * 5 * h * w, 23), cat(n * 8 * h * w);
  const Tensor parts[] = {Tensor(a.data(), {n, 3, h, w}), Tensor(bb.data(), {n, 5, h, w})};
  ConcatChannels(ctx_, parts, Tensor(cat.data(), {n, 8, h, w}));
  for (int b = 0; b < n; ++b)
    for (int ch = 0; ch < 8; ++ch)
      for (int p = 0; p < h * w; ++p) {
        const float want_v =
            ch < 3 ? a[(b * 3 + ch) * h * w + p] : bb[(b * 5 + ch - 3) * h * w + p];
        ASSERT_EQ(cat[(b * 8 + ch) * h * w + p], want_v);
      }
}

TEST_P(Ops, ElementwiseOps) {
  const int n = 2, c = 7, h = 13, w = 13, sz = n * c * h * w;
  Vec a = Random(sz, 24), b = Random(sz, 25), s = Random(n * c, 26), sp = Random(n * h * w, 27),
      y(sz);
  const Shape sh{n, c, h, w};
  Add(ctx_, Tensor(a.data(), sh), Tensor(b.data(), sh), Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i) ASSERT_FLOAT_EQ(y[i], a[i] + b[i]);
  Mul(ctx_, Tensor(a.data(), sh), Tensor(b.data(), sh), Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i) ASSERT_FLOAT_EQ(y[i], a[i] * b[i]);
  MulChannel(ctx_, Tensor(a.data(), sh), s.data(), Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i) ASSERT_FLOAT_EQ(y[i], a[i] * s[i / (h * w)]);
  MulSpatial(ctx_, Tensor(a.data(), sh), Tensor(sp.data(), {n, 1, h, w}), Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i)
    ASSERT_FLOAT_EQ(y[i], a[i] * sp[(i / (c * h * w)) * h * w + i % (h * w)]);
  Blend(ctx_, Tensor(a.data(), sh), Tensor(b.data(), sh), Tensor(sp.data(), {n, 1, h, w}),
        Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i) {
    const float al = sp[(i / (c * h * w)) * h * w + i % (h * w)];
    ASSERT_NEAR(y[i], a[i] * al + b[i] * (1 - al), 1e-6);
  }
  Vec scale = Random(c, 28), bias = Random(c, 29);
  ScaleBiasChannel(ctx_, Tensor(a.data(), sh), scale.data(), bias.data(), Tensor(b.data(), sh),
                   Tensor(y.data(), sh));
  for (int i = 0; i < sz; ++i) {
    const int ch = (i / (h * w)) % c;
    ASSERT_NEAR(y[i], (a[i] + b[i]) * scale[ch] + bias[ch], 1e-6);
  }
}

TEST_P(Ops, PointwiseMlpMatchesTwoConvs) {
  for (auto [n, c, hidden, out, h, w] : std::vector<std::array<int, 6>>{{1, 7, 13, 7, 13, 13},
                                                                        {2, 16, 40, 16, 7, 9},
                                                                        {1, 3, 127, 5, 1, 1},
                                                                        {1, 32, 96, 32, 40, 40}}) {
    Vec x = Random(static_cast<size_t>(n) * c * h * w, 40),
        w1 = Random(static_cast<size_t>(hidden) * c, 41, -0.5f, 0.5f), b1 = Random(hidden, 42),
        w2 = Random(static_cast<size_t>(out) * hidden, 43, -0.5f, 0.5f), b2 = Random(out, 44);
    auto mlp = PointwiseMlp::Create(c, hidden, out, w1, b1, Activation::kGelu, w2, b2);
    ASSERT_TRUE(mlp.ok()) << mlp.status();
    const Vec mid =
        reference::Conv2d(x, n, c, h, w, w1, b1, hidden, 1, 1, 1, 1, 0, 0, 1, Activation::kGelu);
    const Vec want = reference::Conv2d(mid, n, hidden, h, w, w2, b2, out, 1, 1, 1, 1, 0, 0, 1,
                                       Activation::kNone);
    Vec y(want.size());
    mlp->Run(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(y.data(), {n, out, h, w}));
    EXPECT_LT(RelErr(y, want), 1e-5) << c << "->" << hidden << "->" << out << " " << h << "x" << w;
    Vec acc = Random(want.size(), 45), expect = acc;
    for (size_t i = 0; i < expect.size(); ++i) expect[i] += want[i];
    mlp->Run(ctx_, Tensor(x.data(), {n, c, h, w}), Tensor(acc.data(), {n, out, h, w}),
             /*accumulate=*/true);
    EXPECT_LT(RelErr(acc, expect), 1e-5);
  }
}

// Convolutions read and write channel slices of wider tensors (batch stride > sample size).
TEST_P(Ops, ConvOnChannelSlices) {
  const int n = 3, cin = 5, h = 9, w = 7, cout = 6, wide_in = 11, wide_out = 13, in0 = 4, out0 = 2;
  for (auto [k, groups] : std::vector<std::array<int, 2>>{{1, 1}, {3, 1}, {3, 5}}) {
    Vec wide = Random(static_cast<size_t>(n) * wide_in * h * w, 50);
    Vec x(static_cast<size_t>(n) * cin * h * w);
    for (int b = 0; b < n; ++b)
      std::copy_n(wide.begin() + (static_cast<size_t>(b) * wide_in + in0) * h * w, cin * h * w,
                  x.begin() + static_cast<size_t>(b) * cin * h * w);
    const int cout_k = groups == 1 ? cout : cin * 2;
    Vec wt = Random(static_cast<size_t>(cout_k) * (cin / groups) * k * k, 51),
        bias = Random(cout_k, 52);
    auto conv = Conv2d::Create({.in_channels = cin,
                                .out_channels = cout_k,
                                .kernel_h = k,
                                .kernel_w = k,
                                .pad_h = k / 2,
                                .pad_w = k / 2,
                                .groups = groups,
                                .act = Activation::kRelu},
                               wt, bias);
    ASSERT_TRUE(conv.ok());
    const Vec want = reference::Conv2d(x, n, cin, h, w, wt, bias, cout_k, k, k, 1, 1, k / 2, k / 2,
                                       groups, Activation::kRelu);
    Vec out(static_cast<size_t>(n) * wide_out * h * w, -7.0f);
    const Tensor xin = Tensor(wide.data(), {n, wide_in, h, w}).ChannelSlice(in0, in0 + cin);
    const Tensor yout = Tensor(out.data(), {n, wide_out, h, w}).ChannelSlice(out0, out0 + cout_k);
    conv->Run(ctx_, xin, yout);
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < wide_out; ++c)
        for (int p = 0; p < h * w; ++p) {
          const float got = out[(static_cast<size_t>(b) * wide_out + c) * h * w + p];
          if (c < out0 || c >= out0 + cout_k) {
            ASSERT_EQ(got, -7.0f) << "wrote outside the slice: k" << k << " c" << c;
          } else {
            ASSERT_NEAR(got, want[(static_cast<size_t>(b) * cout_k + c - out0) * h * w + p], 1e-5)
                << "k" << k << " g" << groups;
          }
        }
  }
}

TEST(Gemm, ReportsItsInstructionSet) {
  const std::string isa = GemmIsa();
  EXPECT_TRUE(isa == "avx512" || isa == "avx2" || isa == "base") << isa;
  std::printf("[gemm] kernel: %s\n", isa.c_str());
}

TEST_P(Ops, GemmAllTransposeCombinations) {
  const int m = 13, n = 127, k = 7;
  for (bool ta : {false, true})
    for (bool tb : {false, true}) {
      Vec a = Random(m * k, 30), b = Random(k * n, 31), c(m * n);
      Gemm(&pool_, ta, tb, m, n, k, a.data(), ta ? k : m, b.data(), tb ? n : k, c.data(), m, false);
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < n; ++j) {
          double acc = 0;
          for (int p = 0; p < k; ++p)
            acc += double(ta ? a[i * k + p] : a[p * m + i]) * (tb ? b[p * n + j] : b[j * k + p]);
          ASSERT_NEAR(c[j * m + i], acc, 1e-5) << ta << tb << " " << i << "," << j;
        }
    }
}

}  // namespace
}  // namespace potamoi::engine
