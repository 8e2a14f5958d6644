// RunLevel without a server: argument checks, and the time / request bounds holding while
// every call fails (nothing listens on the target).
#include "client/bench/load_generator.h"

#include "gtest/gtest.h"

namespace potamoi::client::bench {
namespace {

std::unique_ptr<rpc::Connection> DeadConnection() {
  rpc::ConnectionOptions o;
  o.targets = {"127.0.0.1:1"};
  return *rpc::Connection::Create(o);
}

Workload OneRequest() {
  Workload w;
  w.requests.emplace_back();
  w.frames.emplace_back();
  return w;
}

TEST(LevelSpec, Labels) {
  EXPECT_EQ(LevelSpec::Closed(4).Label(), "c=4");
  EXPECT_EQ(LevelSpec::Open(12.5, "poisson").Label(), "r=12.5/s");
}

TEST(RunLevel, RejectsBadSpecs) {
  auto conn = DeadConnection();
  LoadOptions o;
  EXPECT_EQ(RunLevel(*conn, OneRequest(), LevelSpec::Closed(0), o).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RunLevel(*conn, OneRequest(), LevelSpec::Open(0, "constant"), o).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RunLevel(*conn, OneRequest(), LevelSpec::Open(5, "bursty"), o).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RunLevel(*conn, Workload{}, LevelSpec::Closed(1), o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

LoadOptions Short() {
  LoadOptions o;
  o.warmup_s = 0.1;
  o.window_s = 0.2;
  o.max_windows = 3;
  o.max_duration_s = 1.0;
  o.drain_s = 1.0;
  return o;
}

TEST(RunLevel, ClosedLoopCountsErrorsAndStopsAtTheRequestBound) {
  auto conn = DeadConnection();
  LoadOptions o = Short();
  o.max_requests = 40;
  absl::StatusOr<LevelResult> r = RunLevel(*conn, OneRequest(), LevelSpec::Closed(2), o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->sent, 40);
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
  EXPECT_EQ(r->summary.ok, 0);
  EXPECT_FALSE(r->stable);
}

TEST(RunLevel, OpenLoopHoldsTheTimeBound) {
  auto conn = DeadConnection();
  absl::StatusOr<LevelResult> r =
      RunLevel(*conn, OneRequest(), LevelSpec::Open(50, "poisson"), Short());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GT(r->sent, 0);
  EXPECT_LE(r->sent, 50 * 2);  // about 50 in the 1 s bound; generous for Poisson
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
  EXPECT_GT(r->summary.errors.count("UNAVAILABLE"), 0u);
}

TEST(RunLevel, StreamModeAgainstNothingIsBounded) {
  auto conn = DeadConnection();
  LoadOptions o = Short();
  o.streaming = true;
  absl::StatusOr<LevelResult> r = RunLevel(*conn, OneRequest(), LevelSpec::Closed(1), o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
  EXPECT_EQ(r->summary.ok, 0);
}

}  // namespace
}  // namespace potamoi::client::bench
