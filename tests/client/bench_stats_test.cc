// Bench bookkeeping: percentiles, summaries, the stability rule, sweep and arrival parsing.
#include <cmath>
#include <thread>
#include <vector>

#include "client/bench/stats.h"
#include "gtest/gtest.h"

namespace potamoi::client::bench {
namespace {

RequestRecord Rec(double latency_ms, int code = 0, bool dropped = false) {
  RequestRecord r;
  r.scheduled = r.sent = Clock::time_point{} + std::chrono::seconds(1);
  r.done = r.scheduled + std::chrono::microseconds(static_cast<int64_t>(latency_ms * 1000));
  r.status_code = code;
  r.dropped = dropped;
  r.queue_ms = 1;
  r.inference_ms = 4;
  r.total_ms = 6;
  r.batch_size = 2;
  r.energy_joules = 0.5;
  return r;
}

TEST(ComputePercentiles, LinearInterpolationLikeNumpy) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  Percentiles p = ComputePercentiles(v);
  EXPECT_DOUBLE_EQ(p.p50, 50.5);  // numpy.percentile(range(1, 101), 50)
  EXPECT_DOUBLE_EQ(p.p90, 90.1);
  EXPECT_DOUBLE_EQ(p.p99, 99.01);
  EXPECT_DOUBLE_EQ(p.mean, 50.5);
  EXPECT_DOUBLE_EQ(p.min, 1);
  EXPECT_DOUBLE_EQ(p.max, 100);
  EXPECT_DOUBLE_EQ(ComputePercentiles({7}).p99, 7);
  EXPECT_DOUBLE_EQ(ComputePercentiles({}).p50, 0);
}

TEST(Summarize, SeparatesErrorsDropsAndSlo) {
  std::vector<RequestRecord> recs = {Rec(10),
                                     Rec(20),
                                     Rec(30),
                                     Rec(40),
                                     Rec(5, /*UNAVAILABLE*/ 14),
                                     Rec(5, 14),
                                     Rec(1, /*RESOURCE_EXHAUSTED*/ 8),
                                     Rec(2, /*CANCELLED*/ 1, /*dropped=*/true)};
  Summary s = Summarize(recs, /*seconds=*/2.0, /*slo_ms=*/25);
  EXPECT_EQ(s.completed, 8);
  EXPECT_EQ(s.ok, 4);  // the dropped frame is neither ok nor an error
  EXPECT_EQ(s.dropped, 1);
  EXPECT_DOUBLE_EQ(s.throughput_rps, 2.0);  // 4 answered / 2 s
  EXPECT_EQ(s.within_slo, 2);
  EXPECT_DOUBLE_EQ(s.goodput_rps, 1.0);
  EXPECT_NEAR(s.latency_ms.p50, 25, 1e-9);
  EXPECT_EQ(s.errors.at("UNAVAILABLE"), 2);
  EXPECT_EQ(s.errors.at("RESOURCE_EXHAUSTED"), 1);
  EXPECT_EQ(s.errors.count("CANCELLED"), 0u);
  EXPECT_DOUBLE_EQ(s.queue_ms, 1);
  EXPECT_DOUBLE_EQ(s.inference_ms, 4);
  EXPECT_DOUBLE_EQ(s.batch_size, 2);
  EXPECT_DOUBLE_EQ(s.energy_joules, 0.5);
  // Without an SLO goodput equals throughput.
  EXPECT_DOUBLE_EQ(Summarize(recs, 2.0, 0).goodput_rps, 2.0);
}

TEST(Summarize, OpenLoopLatencyCountsFromTheScheduledTime) {
  RequestRecord r = Rec(10);
  r.sent = r.scheduled + std::chrono::milliseconds(50);  // sent late
  r.done = r.sent + std::chrono::milliseconds(10);
  EXPECT_NEAR(Summarize({r}, 1, 0).latency_ms.p50, 60, 1e-9);
}

Summary Window(double rps, double p50) {
  Summary s;
  s.throughput_rps = rps;
  s.latency_ms.p50 = p50;
  return s;
}

TEST(Recorder, WindowsAreHalfOpenWhateverOrderTheRecordsArrive) {
  const Clock::time_point t0 = Clock::time_point{} + std::chrono::seconds(5);
  auto done_at = [&](int ms, int code) {
    RequestRecord r;
    r.scheduled = r.sent = t0;
    r.done = t0 + std::chrono::milliseconds(ms);
    r.status_code = code;
    return r;
  };
  Recorder rec;
  for (int ms : {30, 10, 20, 40, 0, 20}) rec.Add(done_at(ms, ms));
  ASSERT_EQ(rec.size(), 6u);
  const std::vector<RequestRecord> w =
      rec.Between(t0 + std::chrono::milliseconds(10), t0 + std::chrono::milliseconds(30));
  ASSERT_EQ(w.size(), 3u);  // 10, 20, 20; 30 is the window's open end
  EXPECT_EQ(w[0].status_code, 10);
  EXPECT_EQ(w[1].status_code, 20);
  EXPECT_EQ(w[2].status_code, 20);
  EXPECT_EQ(rec.Between(t0, t0 + std::chrono::milliseconds(41)).size(), 6u);
  EXPECT_TRUE(rec.Between(t0 + std::chrono::milliseconds(41), t0 + std::chrono::hours(1)).empty());
  EXPECT_TRUE(rec.Between(t0 + std::chrono::milliseconds(30), t0).empty());  // reversed
}

TEST(Recorder, ConcurrentAddsAreAllCountedOnce) {
  const Clock::time_point t0 = Clock::now();
  Recorder rec;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&rec, t0, t] {
      for (int i = 0; i < 500; ++i) {
        RequestRecord r;
        r.done = t0 + std::chrono::microseconds(i * 4 + t);
        rec.Add(r);
      }
    });
  }
  for (std::thread& th : threads) th.join();
  const std::vector<RequestRecord> all = rec.Between(t0, t0 + std::chrono::seconds(1));
  ASSERT_EQ(all.size(), 2000u);
  for (size_t i = 1; i < all.size(); ++i) EXPECT_LE(all[i - 1].done, all[i].done);
}

TEST(IsStable, ThreeWindowsWithinPercent) {
  EXPECT_FALSE(IsStable({Window(100, 10), Window(101, 10)}, 10, 3));
  EXPECT_TRUE(
      IsStable({Window(50, 30), Window(100, 10), Window(105, 10.5), Window(98, 9.7)}, 10, 3));
  // Throughput off by more than 10 % of the mean.
  EXPECT_FALSE(IsStable({Window(100, 10), Window(100, 10), Window(130, 10)}, 10, 3));
  // Latency off.
  EXPECT_FALSE(IsStable({Window(100, 10), Window(100, 10), Window(100, 14)}, 10, 3));
  // Nothing answered is never stable.
  EXPECT_FALSE(IsStable({Window(0, 0), Window(0, 0), Window(0, 0)}, 10, 3));
}

TEST(ParseSweep, RangesAndLists) {
  EXPECT_EQ(*ParseSweep("1:16:2", 1), (std::vector<double>{1, 3, 5, 7, 9, 11, 13, 15}));
  EXPECT_EQ(*ParseSweep("2:8:2", 1), (std::vector<double>{2, 4, 6, 8}));
  EXPECT_EQ(*ParseSweep("1:3", 1), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(*ParseSweep("1,2,4,8", 1), (std::vector<double>{1, 2, 4, 8}));
  EXPECT_EQ(*ParseSweep("4", 1), (std::vector<double>{4}));
  EXPECT_EQ(ParseSweep("0.1:0.3:0.1", 0)->size(), 3u);
  for (const char* bad : {"", "a", "1:2:0", "5:1", "1:2:3:4", "0", "1,,2"}) {
    EXPECT_FALSE(ParseSweep(bad, 1).ok()) << bad;
  }
}

TEST(ArrivalSchedule, ConstantIsEvenlySpaced) {
  ArrivalSchedule s = *ArrivalSchedule::Create("constant", 4, 1);
  EXPECT_DOUBLE_EQ(s.Next(), 0);
  EXPECT_DOUBLE_EQ(s.Next(), 0.25);
  EXPECT_DOUBLE_EQ(s.Next(), 0.5);
  EXPECT_FALSE(ArrivalSchedule::Create("constant", 0, 1).ok());
  EXPECT_FALSE(ArrivalSchedule::Create("bursty", 1, 1).ok());
}

TEST(ArrivalSchedule, PoissonHasTheRightMeanAndIsSeeded) {
  ArrivalSchedule a = *ArrivalSchedule::Create("poisson", 50, 7);
  ArrivalSchedule b = *ArrivalSchedule::Create("poisson", 50, 7);
  double t = 0, prev = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    t = a.Next();
    ASSERT_GT(t, prev) << "arrival " << i;
    prev = t;
    ASSERT_EQ(t, b.Next()) << "arrival " << i;
  }
  EXPECT_NEAR(n / t, 50, 2.0);  // mean rate within 4 %
}

TEST(StatusCodeName, KnownAndUnknown) {
  EXPECT_EQ(StatusCodeName(0), "OK");
  EXPECT_EQ(StatusCodeName(14), "UNAVAILABLE");
  EXPECT_EQ(StatusCodeName(16), "UNAUTHENTICATED");
  EXPECT_EQ(StatusCodeName(99), "CODE_99");
}

}  // namespace
}  // namespace potamoi::client::bench
