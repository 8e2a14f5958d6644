#include "server/batcher/latency_model.h"

#include "gtest/gtest.h"

namespace potamoi::server::batcher {
namespace {

TEST(BatchLatencyModel, InitialEstimateUntilTheFirstMeasurement) {
  BatchLatencyModel m(8, absl::Milliseconds(4), 0.2);
  EXPECT_EQ(m.Estimate(1), absl::Milliseconds(4));
  EXPECT_EQ(m.Estimate(8), absl::Milliseconds(4));
  EXPECT_EQ(BatchLatencyModel(8, absl::ZeroDuration(), 0.2).Estimate(3), absl::ZeroDuration());
}

TEST(BatchLatencyModel, EachSizeKeepsItsOwnMovingAverage) {
  BatchLatencyModel m(8, absl::ZeroDuration(), 0.5);
  m.Observe(8, absl::Milliseconds(80));
  m.Observe(1, absl::Milliseconds(30));
  m.Observe(1, absl::Milliseconds(10));  // the first replaced; then the average
  EXPECT_EQ(m.Estimate(1), absl::Milliseconds(20));
  EXPECT_EQ(m.Estimate(8), absl::Milliseconds(80));
}

TEST(BatchLatencyModel, UnmeasuredSizesScaleFromTheNearestMeasured) {
  BatchLatencyModel m(8, absl::Milliseconds(999), 0.2);
  m.Observe(4, absl::Milliseconds(40));
  EXPECT_EQ(m.Estimate(2), absl::Milliseconds(20));
  EXPECT_EQ(m.Estimate(8), absl::Milliseconds(80));
  m.Observe(8, absl::Milliseconds(60));
  EXPECT_EQ(m.Estimate(7), absl::Milliseconds(52.5));  // 8 is nearer than 4
  EXPECT_EQ(m.Estimate(6), absl::Milliseconds(45));    // a tie goes to the larger size
}

TEST(BatchLatencyModel, SizesOutsideTheRangeAreClamped) {
  BatchLatencyModel m(4, absl::ZeroDuration(), 0.2);
  m.Observe(0, absl::Milliseconds(5));   // counted as a batch of one
  m.Observe(9, absl::Milliseconds(30));  // counted as a full batch
  EXPECT_EQ(m.Estimate(-3), absl::Milliseconds(5));
  EXPECT_EQ(m.Estimate(4), absl::Milliseconds(30));
  EXPECT_EQ(m.Estimate(100), absl::Milliseconds(30));
}

}  // namespace
}  // namespace potamoi::server::batcher
