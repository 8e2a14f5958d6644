// Micro-benchmarks of the dense kernels against a plain Eigen GEMM of the same FLOPs in the
// same run (target: dense kernels >= 60% of the plain GEMM's GFLOP/s). Shapes are taken
// from sa24 at 640x640. Counters: GFLOPS = 2 * MACs / s.
//
//   build/engine/ops/engine_ops_bench [--benchmark_filter=Conv3x3]
// Arguments are {..., threads}; the plain GEMM is single-threaded (Eigen without OpenMP),
// so compare it with the threads=1 rows.
#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "benchmark/benchmark.h"
#include "engine/ops/attention.h"
#include "engine/ops/conv2d.h"
#include "engine/ops/pointwise_mlp.h"

namespace potamoi::engine {
namespace {

std::vector<float> Random(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(-1, 1);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

void SetFlops(benchmark::State& state, double macs) {
  state.counters["GFLOPS"] =
      benchmark::Counter(2 * macs * state.iterations() / 1e9, benchmark::Counter::kIsRate);
}

// Plain Eigen: C[m, n] = A[m, k] * B[k, n], column-major, one thread.
void BM_EigenGemm(benchmark::State& state) {
  const int m = state.range(0), n = state.range(1), k = state.range(2);
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(m, k), b = Eigen::MatrixXf::Random(k, n), c(m, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
  SetFlops(state, double(m) * n * k);
}
// GEMM shapes of the convs below: (M = pixels, N = out channels, K = in*k*k).
BENCHMARK(BM_EigenGemm)
    ->Args({6400, 128, 1152})  // conv3x3 128->128 @80x80
    ->Args({1600, 256, 2304})  // conv3x3 256->256 @40x40
    ->Args({1600, 1024, 256})  // conv1x1 256->1024 @40x40 (ffn fc1)
    ->Args({25600, 64, 256})   // conv1x1 256->64 @160x160 (ffn fc2)
    ->Args({400, 400, 32})     // attention scores, one head
    ->Unit(benchmark::kMillisecond);

void BM_Conv(benchmark::State& state) {
  const int cin = state.range(0), cout = state.range(1), hw = state.range(2), k = state.range(3),
            groups = state.range(4), threads = state.range(5);
  ThreadPool pool(threads);
  Arena arena;
  OpContext ctx{&pool, &arena};
  auto conv = Conv2d::Create({.in_channels = cin,
                              .out_channels = cout,
                              .kernel_h = k,
                              .kernel_w = k,
                              .pad_h = k / 2,
                              .pad_w = k / 2,
                              .groups = groups,
                              .act = Activation::kRelu},
                             Random(size_t(cout) * (cin / groups) * k * k, 1), Random(cout, 2));
  std::vector<float> x = Random(size_t(cin) * hw * hw, 3), y(size_t(cout) * hw * hw);
  const Tensor xt(x.data(), {1, cin, hw, hw}), yt(y.data(), {1, cout, hw, hw});
  for (auto _ : state) {
    conv->Run(ctx, xt, yt);
    benchmark::DoNotOptimize(y.data());
  }
  SetFlops(state, double(conv->Macs(xt.shape())));
}
BENCHMARK(BM_Conv)
    ->ArgNames({"cin", "cout", "hw", "k", "g", "thr"})
    ->Args({128, 128, 80, 3, 1, 1})
    ->Args({128, 128, 80, 3, 1, 2})
    ->Args({256, 256, 40, 3, 1, 1})
    ->Args({256, 256, 40, 3, 1, 2})
    ->Args({256, 1024, 40, 1, 1, 1})
    ->Args({256, 1024, 40, 1, 1, 2})
    ->Args({256, 64, 160, 1, 1, 1})
    ->Args({64, 64, 160, 7, 64, 1})  // depthwise 7x7 (ffn dw, stage 1)
    ->Args({64, 64, 160, 7, 64, 2})
    ->Args({256, 256, 40, 7, 256, 1})  // depthwise 7x7, stage 3
    ->Args({64, 64, 160, 3, 64, 1})    // depthwise 3x3 (RepMixer)
    ->Unit(benchmark::kMillisecond);

// FastViT ConvFFN core, stage 3: 256 -> 1024 -> 256 at 40x40 (fused, pixel-chunked).
void BM_PointwiseMlp(benchmark::State& state) {
  const int c = state.range(0), hidden = state.range(1), hw = state.range(2),
            threads = state.range(3);
  ThreadPool pool(threads);
  Arena arena;
  OpContext ctx{&pool, &arena};
  auto mlp = PointwiseMlp::Create(c, hidden, c, Random(size_t(c) * hidden, 1), Random(hidden, 2),
                                  Activation::kGelu, Random(size_t(c) * hidden, 3), Random(c, 4));
  std::vector<float> x = Random(size_t(c) * hw * hw, 5), y(x.size());
  const Tensor xt(x.data(), {1, c, hw, hw}), yt(y.data(), {1, c, hw, hw});
  for (auto _ : state) {
    mlp->Run(ctx, xt, yt);
    benchmark::DoNotOptimize(y.data());
  }
  SetFlops(state, double(mlp->Macs(int64_t(hw) * hw)));
}
BENCHMARK(BM_PointwiseMlp)
    ->ArgNames({"c", "hidden", "hw", "thr"})
    ->Args({256, 1024, 40, 1})
    ->Args({256, 1024, 40, 2})
    ->Args({64, 256, 160, 1})
    ->Unit(benchmark::kMillisecond);

// FastViT stage-4 self attention at 640 (N = 400 tokens, 16 heads of 32, channel-major)
// and ALBERT (L = 50, 12 heads of 64, token-major).
void BM_Attention(benchmark::State& state) {
  const int n = state.range(0), heads = state.range(1), dh = state.range(2),
            channel_major = state.range(3), threads = state.range(4);
  ThreadPool pool(threads);
  Arena arena;
  OpContext ctx{&pool, &arena};
  const int d = heads * dh;
  std::vector<float> q = Random(size_t(n) * d, 1), k = Random(size_t(n) * d, 2),
                     v = Random(size_t(n) * d, 3), o(size_t(n) * d);
  const TokenLayout lay = channel_major ? TokenLayout::kChannelMajor : TokenLayout::kTokenMajor;
  const int64_t ld = channel_major ? n : d;
  for (auto _ : state) {
    MultiHeadAttention(
        ctx, {.batch = 1, .heads = heads, .lq = n, .lk = n, .head_dim = dh, .scale = 0.1f},
        {q.data(), 0, ld, lay}, {k.data(), 0, ld, lay}, {v.data(), 0, ld, lay},
        {o.data(), 0, ld, lay});
    benchmark::DoNotOptimize(o.data());
  }
  SetFlops(state, 2.0 * n * n * d);
}
BENCHMARK(BM_Attention)
    ->ArgNames({"n", "heads", "dh", "cm", "thr"})
    ->Args({400, 16, 32, 1, 1})
    ->Args({400, 16, 32, 1, 2})
    ->Args({50, 12, 64, 0, 1})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace potamoi::engine

BENCHMARK_MAIN();
