#include "engine/ops/gemm.h"

#include <algorithm>

namespace potamoi::engine {
namespace internal {

using GemmFn = void (*)(bool, bool, int64_t, int64_t, int64_t, const float*, int64_t, const float*,
                        int64_t, float*, int64_t, bool);
void GemmEigenBase(bool, bool, int64_t, int64_t, int64_t, const float*, int64_t, const float*,
                   int64_t, float*, int64_t, bool);
#if POTAMOI_GEMM_DISPATCH
void GemmEigenAvx2(bool, bool, int64_t, int64_t, int64_t, const float*, int64_t, const float*,
                   int64_t, float*, int64_t, bool);
void GemmEigenAvx512(bool, bool, int64_t, int64_t, int64_t, const float*, int64_t, const float*,
                     int64_t, float*, int64_t, bool);
#endif

namespace {

struct Variant {
  GemmFn fn;
  const char* name;
};

Variant Select() {
#if POTAMOI_GEMM_DISPATCH
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("fma"))
    return {GemmEigenAvx512, "avx512"};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    return {GemmEigenAvx2, "avx2"};
#endif
  return {GemmEigenBase, "base"};
}

const Variant& Selected() {
  static const Variant v = Select();
  return v;
}

}  // namespace
}  // namespace internal

const char* GemmIsa() { return internal::Selected().name; }

void GemmSingle(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a,
                int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc, bool accumulate) {
  if (m <= 0 || n <= 0) return;
  if (k <= 0) {
    if (!accumulate)
      for (int64_t j = 0; j < n; ++j) std::fill(c + j * ldc, c + j * ldc + m, 0.0f);
    return;
  }
  internal::Selected().fn(trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate);
}

void Gemm(ThreadPool* pool, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k,
          const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
          bool accumulate, GemmEpilogue epilogue) {
  const int threads = NumThreads(pool);
  // Below ~2 MFLOP the fork/join costs more than it saves.
  const bool split = threads > 1 && m * n * k >= (1 << 20);
  const bool split_m = m >= n;
  const int64_t extent = split_m ? m : n;
  // Blocks are multiples of 16 rows/columns so SIMD panels stay whole.
  const int64_t parts = split ? std::min<int64_t>(threads, std::max<int64_t>(1, extent / 16)) : 1;
  auto run = [&](int64_t p0, int64_t p1, int) {
    for (int64_t p = p0; p < p1; ++p) {
      int64_t e0 = extent * p / parts, e1 = extent * (p + 1) / parts;
      if (parts > 1) {
        e0 = e0 / 16 * 16;
        e1 = p + 1 == parts ? extent : e1 / 16 * 16;
      }
      if (e1 <= e0) continue;
      if (split_m) {
        const float* ap = trans_a ? a + e0 * lda : a + e0;
        GemmSingle(trans_a, trans_b, e1 - e0, n, k, ap, lda, b, ldb, c + e0, ldc, accumulate);
        epilogue(e0, e1, 0, n);
      } else {
        const float* bp = trans_b ? b + e0 : b + e0 * ldb;
        GemmSingle(trans_a, trans_b, m, e1 - e0, k, a, lda, bp, ldb, c + e0 * ldc, ldc, accumulate);
        epilogue(0, m, e0, e1);
      }
    }
  };
  ParallelForRange(pool, parts, run);
}

void Gemm(ThreadPool* pool, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k,
          const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
          bool accumulate) {
  Gemm(pool, trans_a, trans_b, m, n, k, a, lda, b, ldb, c, ldc, accumulate,
       [](int64_t, int64_t, int64_t, int64_t) {});
}

}  // namespace potamoi::engine
