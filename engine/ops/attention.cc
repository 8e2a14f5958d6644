#include "engine/ops/attention.h"

#include <algorithm>

#include "engine/base/check.h"
#include "engine/ops/gemm.h"
#include "engine/ops/softmax.h"

namespace potamoi::engine {

void MultiHeadAttention(const OpContext& ctx, const AttentionParams& p, const AttentionOperand& q,
                        const AttentionOperand& k, const AttentionOperand& v,
                        const AttentionOutput& o) {
  POTAMOI_CHECK(ctx.scratch != nullptr);
  POTAMOI_DCHECK(k.layout == v.layout);
  const int64_t dh = p.head_dim, lk = p.lk;
  const int threads = ctx.n_threads();
  // Query blocks: scores of ~64K floats, and enough blocks to occupy the pool.
  // min(max(...)), not std::clamp: with fewer than 16 queries the bounds cross (UB).
  int64_t block = std::min(std::max<int64_t>((1 << 16) / std::max<int64_t>(lk, 1), 16),
                           std::max<int64_t>(p.lq, 1));
  const int64_t bh = p.batch * p.heads;
  if (bh < threads)
    block = std::min(block, std::max<int64_t>(16, (p.lq * bh + threads - 1) / threads));
  block = std::min(block, p.lq);
  const int64_t blocks = (p.lq + block - 1) / block;
  ArenaScope scope(*ctx.scratch);
  const int64_t sf = (block * lk + 15) / 16 * 16;
  float* sbufs = ctx.scratch->AllocFloats(sf * threads);
  const bool q_tok = q.layout == TokenLayout::kTokenMajor,
             kv_tok = k.layout == TokenLayout::kTokenMajor;
  const bool o_tok = o.layout == TokenLayout::kTokenMajor;

  ParallelForRange(ctx.pool, bh * blocks, [&](int64_t t0, int64_t t1, int worker) {
    float* s = sbufs + worker * sf;
    for (int64_t t = t0; t < t1; ++t) {
      const int64_t b = t / (p.heads * blocks), h = (t / blocks) % p.heads;
      const int64_t r0 = (t % blocks) * block, rows = std::min(p.lq, r0 + block) - r0;
      // Head views: token-major head h starts at column h*dh; channel-major at row h*dh.
      const float* qh =
          q.data + b * q.batch_stride + (q_tok ? r0 * q.ld + h * dh : h * dh * q.ld + r0);
      const float* kh = k.data + b * k.batch_stride + (kv_tok ? h * dh : h * dh * k.ld);
      const float* vh = v.data + b * v.batch_stride + (kv_tok ? h * dh : h * dh * v.ld);
      float* oh = o.data + b * o.batch_stride + (o_tok ? r0 * o.ld + h * dh : h * dh * o.ld + r0);
      // S^T (col-major [lk, rows]) = K [lk, dh] * Q^T [dh, rows]; S is row-major [rows, lk].
      GemmSingle(kv_tok, !q_tok, lk, rows, dh, kh, k.ld, qh, q.ld, s, lk, false);
      SoftmaxRows(s, rows, lk, p.scale, p.mask ? p.mask + b * p.mask_stride : nullptr);
      if (o_tok) {
        // O^T (col-major [dh, rows]) = V^T [dh, lk] * P^T [lk, rows].
        GemmSingle(!kv_tok, false, dh, rows, lk, vh, v.ld, s, lk, oh, o.ld, false);
      } else {
        // O (col-major [rows, dh]) = P [rows, lk] * V [lk, dh].
        GemmSingle(true, kv_tok, rows, dh, lk, s, lk, vh, v.ld, oh, o.ld, false);
      }
    }
  });
}

}  // namespace potamoi::engine
