// Batch execution time by batch size, learned from measured batches: the batcher's basis
// for shedding requests that cannot meet their deadline and for closing a batch early.
// A lone request must not be judged by the time of a full batch (nor a full batch by a
// lone request's), so each size keeps its own moving average; a size not measured yet
// is scaled linearly from the nearest measured one.
//
//   BatchLatencyModel m(/*max_batch_size=*/8, absl::ZeroDuration(), /*alpha=*/0.2);
//   m.Observe(8, absl::Milliseconds(40));
//   m.Estimate(2);   // 10 ms until a batch of 2 is measured
//
// Not thread-safe: the batcher calls it under its lock.
#pragma once

#include <vector>

#include "absl/time/time.h"

namespace potamoi::server::batcher {

class BatchLatencyModel {
 public:
  // `initial`: the estimate for every size until the first measurement (zero: unknown).
  // `alpha`: the newest measurement's weight in a size's moving average, in (0, 1].
  BatchLatencyModel(int max_batch_size, absl::Duration initial, double alpha);

  // A batch of `batch_size` requests (clamped to [1, max_batch_size]) ran in `elapsed`.
  // A size's first measurement replaces the initial estimate.
  void Observe(int batch_size, absl::Duration elapsed);

  // The expected execution time of a batch of `batch_size` (clamped to [1, max]); zero when
  // nothing has been measured and no initial estimate was given.
  absl::Duration Estimate(int batch_size) const;

 private:
  int Clamp(int batch_size) const;

  std::vector<absl::Duration> average_;  // by batch size - 1
  std::vector<bool> measured_;
  bool any_measured_ = false;
  absl::Duration initial_;
  double alpha_;
};

}  // namespace potamoi::server::batcher
