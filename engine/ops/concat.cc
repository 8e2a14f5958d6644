#include "engine/ops/concat.h"

#include <cstring>

#include "engine/base/check.h"

namespace potamoi::engine {

void ConcatChannels(const OpContext& ctx, std::span<const Tensor> inputs, const Tensor& y) {
  const int64_t n = y.n(), hw = y.plane(), parts = static_cast<int64_t>(inputs.size());
  ParallelForRange(
      y.numel() >= (1 << 16) ? ctx.pool : nullptr, n * parts, [&](int64_t t0, int64_t t1, int) {
        for (int64_t t = t0; t < t1; ++t) {
          const int64_t b = t / parts, i = t % parts;
          int64_t offset = 0;
          for (int64_t j = 0; j < i; ++j) offset += inputs[j].c();
          const Tensor& x = inputs[i];
          POTAMOI_DCHECK(x.n() == n && x.plane() == hw);
          std::memcpy(y.sample_data(b) + offset * hw, x.sample_data(b), x.c() * hw * sizeof(float));
        }
      });
}

}  // namespace potamoi::engine
