// GEMM: the matrix-multiply core behind conv2d (1x1 and im2col), linear and attention,
// implemented with Eigen's blocked GEMM, compiled three times (base flags, AVX2+FMA,
// AVX-512) and dispatched at run time, so portable binaries run the widest kernel the CPU
// has. BLAS conventions: column-major operands,
//   C[m, n] = op(A)[m, k] * op(B)[k, n]  (+ C[m, n] when accumulate)
// with op(X) = X or X^T, leading dimensions lda/ldb/ldc (>= rows of the stored matrix).
// A row-major matrix is a column-major one transposed, so row-major callers swap roles
// (see Linear).
//
// GemmSingle runs on the calling thread. Gemm splits the larger of m and n into one block
// per pool thread (each thread packs only its share of the operands) and calls
// `epilogue(m0, m1, n0, n1)` on each finished block of C from the thread that computed
// it, so bias and activation are applied while the block is in cache.
#pragma once

#include <cstdint>

#include "absl/functional/function_ref.h"
#include "engine/base/thread_pool.h"

namespace potamoi::engine {

// The instruction set of the GEMM kernel in use: "avx512", "avx2" or "base" (the build's
// flags). Chosen once at first use from the CPU (x86-64 builds have all three compiled in).
const char* GemmIsa();

void GemmSingle(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a,
                int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc, bool accumulate);

using GemmEpilogue = absl::FunctionRef<void(int64_t m0, int64_t m1, int64_t n0, int64_t n1)>;

void Gemm(ThreadPool* pool, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k,
          const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
          bool accumulate, GemmEpilogue epilogue);
void Gemm(ThreadPool* pool, bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k,
          const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
          bool accumulate);

}  // namespace potamoi::engine
