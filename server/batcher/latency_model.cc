#include "server/batcher/latency_model.h"

#include <algorithm>

namespace potamoi::server::batcher {

BatchLatencyModel::BatchLatencyModel(int max_batch_size, absl::Duration initial, double alpha)
    : average_(static_cast<size_t>(std::max(max_batch_size, 1)), absl::ZeroDuration()),
      measured_(average_.size(), false),
      initial_(initial),
      alpha_(alpha) {}

int BatchLatencyModel::Clamp(int batch_size) const {
  return std::clamp(batch_size, 1, static_cast<int>(average_.size()));
}

void BatchLatencyModel::Observe(int batch_size, absl::Duration elapsed) {
  const size_t i = static_cast<size_t>(Clamp(batch_size) - 1);
  average_[i] = measured_[i] ? alpha_ * elapsed + (1 - alpha_) * average_[i] : elapsed;
  measured_[i] = true;
  any_measured_ = true;
}

absl::Duration BatchLatencyModel::Estimate(int batch_size) const {
  const int size = Clamp(batch_size);
  if (!any_measured_) return initial_;
  // The nearest measured size (the larger on a tie: the safer guess), scaled by size.
  const int n = static_cast<int>(average_.size());
  for (int d = 0; d < n; ++d) {
    for (int m : {size + d, size - d}) {
      if (m >= 1 && m <= n && measured_[m - 1]) {
        return m == size ? average_[m - 1] : average_[m - 1] * size / m;
      }
    }
  }
  return initial_;  // unreachable: some size was measured
}

}  // namespace potamoi::server::batcher
