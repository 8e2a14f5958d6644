// The metrics registry and the text format, without HTTP.
#include "server/metrics/registry.h"

#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/metrics/metrics.h"
#include "server/metrics/text_serializer.h"

namespace potamoi::server::metrics {
namespace {

using ::testing::HasSubstr;

TEST(Registry, CounterFamilyByLabels) {
  Registry r;
  auto& family = BuildCounter().Name("x_total").Help("X.").Register(r);
  Counter& a = family.Add({{"code", "OK"}});
  Counter& again = family.Add({{"code", "OK"}});
  EXPECT_EQ(&a, &again) << "same labels, same member";
  a.Increment();
  a.Increment(2.5);
  a.Increment(-1);  // ignored: counters only go up
  EXPECT_DOUBLE_EQ(a.Value(), 3.5);
  EXPECT_TRUE(family.Has({{"code", "OK"}}));
  family.Remove(&a);
  EXPECT_FALSE(family.Has({{"code", "OK"}}));
}

TEST(Registry, SameNameReturnsSameFamily) {
  Registry r;
  auto& f1 = BuildGauge().Name("g").Help("G.").Register(r);
  auto& f2 = BuildGauge().Name("g").Help("G.").Register(r);
  EXPECT_EQ(&f1, &f2);
  EXPECT_EQ(r.Collect().size(), 1u);
}

TEST(RegistryDeathTest, InvalidNameAborts) {
  Registry r;
  EXPECT_DEATH(BuildCounter().Name("bad-name").Help("").Register(r), "invalid metric name");
  auto& f = BuildGauge().Name("ok").Help("").Register(r);
  EXPECT_DEATH(f.Add({{"le", "1"}}), "invalid label name");
  EXPECT_DEATH(BuildCounter().Name("ok").Help("").Register(r), "redefined");
}

TEST(Histogram, BucketsAreCumulativeWithInclusiveUpperBounds) {
  Histogram h({1, 2, 5});
  for (double v : {0.5, 1.0, 1.5, 2.0, 7.0}) h.Observe(v);
  ClientMetric m = h.Collect();
  ASSERT_EQ(m.histogram.bucket.size(), 4u);
  EXPECT_EQ(m.histogram.bucket[0].cumulative_count, 2u);  // 0.5, 1.0 (le is inclusive)
  EXPECT_EQ(m.histogram.bucket[1].cumulative_count, 4u);
  EXPECT_EQ(m.histogram.bucket[2].cumulative_count, 4u);
  EXPECT_EQ(m.histogram.bucket[3].cumulative_count, 5u);
  EXPECT_TRUE(std::isinf(m.histogram.bucket[3].upper_bound));
  EXPECT_EQ(m.histogram.sample_count, 5u);
  EXPECT_DOUBLE_EQ(m.histogram.sample_sum, 12.0);
}

TEST(Histogram, ConcurrentObservationsAreAllCounted) {
  Histogram h({0.5});
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&h] {
      for (int i = 0; i < 10000; ++i) h.Observe(1.0);
    });
  }
  for (auto& t : threads) t.join();
  ClientMetric m = h.Collect();
  EXPECT_EQ(m.histogram.sample_count, 40000u);
  EXPECT_DOUBLE_EQ(m.histogram.sample_sum, 40000.0);
}

TEST(TextSerializer, WritesExpositionFormat) {
  Registry r;
  BuildCounter()
      .Name("potamoi_x_total")
      .Help("Line one\nback\\slash")
      .Register(r)
      .Add({{"method", "Ground"}, {"code", "OK"}})
      .Increment(3);
  BuildGauge()
      .Name("potamoi_g")
      .Help("G.")
      .Labels({{"const", "c"}})
      .Register(r)
      .Add({{"v", "a\"b\\c\nd"}})
      .Set(0.25);
  BuildHistogram()
      .Name("potamoi_h_seconds")
      .Help("H.")
      .Register(r)
      .Add({}, Histogram::BucketBoundaries{0.1, 1})
      .Observe(0.5);
  const std::string text = TextSerializer().Serialize(r.Collect());
  EXPECT_EQ(text,
            "# HELP potamoi_x_total Line one\\nback\\\\slash\n"
            "# TYPE potamoi_x_total counter\n"
            "potamoi_x_total{code=\"OK\",method=\"Ground\"} 3\n"
            "# HELP potamoi_g G.\n"
            "# TYPE potamoi_g gauge\n"
            "potamoi_g{const=\"c\",v=\"a\\\"b\\\\c\\nd\"} 0.25\n"
            "# HELP potamoi_h_seconds H.\n"
            "# TYPE potamoi_h_seconds histogram\n"
            "potamoi_h_seconds_bucket{le=\"0.1\"} 0\n"
            "potamoi_h_seconds_bucket{le=\"1\"} 1\n"
            "potamoi_h_seconds_bucket{le=\"+Inf\"} 1\n"
            "potamoi_h_seconds_sum 0.5\n"
            "potamoi_h_seconds_count 1\n");
}

TEST(TextSerializer, FormatsSpecialValues) {
  EXPECT_EQ(FormatDouble(std::numeric_limits<double>::quiet_NaN()), "NaN");
  EXPECT_EQ(FormatDouble(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatDouble(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(FormatDouble(1e21), "1e+21");
  EXPECT_EQ(FormatDouble(0.1), "0.1");
}

TEST(Metrics, SamplersRunBeforeCollect) {
  Metrics m;
  int calls = 0;
  const int handle = m.AddSampler([&] {
    ++calls;
    m.queue_depth_batch().Set(7);
  });
  m.Collect();
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(m.queue_depth_batch().Value(), 7);
  m.RemoveSampler(handle);
  m.Collect();
  EXPECT_EQ(calls, 1);
}

TEST(Metrics, RequestCountersByMethodAndCode) {
  Metrics m;
  m.Requests(Method::kGround, 0).Increment();
  m.Requests(Method::kGround, 8).Increment(2);
  m.Requests(Method::kGround, 0).Increment();
  const std::string text = TextSerializer().Serialize(m.Collect());
  EXPECT_THAT(text, HasSubstr("potamoi_requests_total{code=\"OK\",method=\"Ground\"} 2\n"));
  EXPECT_THAT(
      text, HasSubstr("potamoi_requests_total{code=\"RESOURCE_EXHAUSTED\",method=\"Ground\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("potamoi_batches_total{reason=\"deadline\"} 0\n"));
}

// After a fallback from RAPL to the CPU model, a scrape shows the model's watts only: the
// RAPL gauge held its last reading forever. The energy counters both stay (a total).
TEST(Metrics, PowerGaugeFollowsTheSourceInUse) {
  Metrics m;
  m.SetPowerWatts("rapl", 30);
  m.EnergyJoules("rapl").Increment(60);
  std::string text = TextSerializer().Serialize(m.Collect());
  EXPECT_THAT(text, HasSubstr("potamoi_power_watts{source=\"rapl\"} 30\n"));
  m.SetPowerWatts("cpu_model", 12.5);
  m.EnergyJoules("cpu_model").Increment(25);
  text = TextSerializer().Serialize(m.Collect());
  EXPECT_THAT(text, HasSubstr("potamoi_power_watts{source=\"cpu_model\"} 12.5\n"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("potamoi_power_watts{source=\"rapl\"}")));
  EXPECT_THAT(text, HasSubstr("potamoi_energy_joules_total{source=\"rapl\"} 60\n"));
  m.SetPowerWatts("cpu_model", 13);
  EXPECT_THAT(TextSerializer().Serialize(m.Collect()),
              HasSubstr("potamoi_power_watts{source=\"cpu_model\"} 13\n"));
}

}  // namespace
}  // namespace potamoi::server::metrics
