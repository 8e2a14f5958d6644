// RunLevel without a server: argument checks, and the time / request bounds holding while
// every call fails (nothing listens on the target).
#include "client/bench/load_generator.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "absl/strings/str_cat.h"
#include "client/bench/report.h"
#include "gtest/gtest.h"
#include "tests/client/misbehaving_stream_server.h"

namespace potamoi::client::bench {
namespace {

std::unique_ptr<rpc::Connection> ConnectionTo(const std::string& target) {
  rpc::ConnectionOptions o;
  o.targets = {target};
  return *rpc::Connection::Create(o);
}

std::unique_ptr<rpc::Connection> DeadConnection() { return ConnectionTo("127.0.0.1:1"); }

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

// The offered rate goes into the CSV as given: small rates were rounded to one decimal.
TEST(Report, FullTableKeepsTheOfferedRate) {
  for (double rate : {0.05, 12.5, 250.0}) {
    LevelResult r;
    r.spec = LevelSpec::Open(rate, "constant");
    const output::Table t = FullTable({r});
    ASSERT_EQ(t.rows().size(), 1u);
    EXPECT_EQ(t.rows()[0][2], absl::StrCat(rate)) << rate;
  }
  LevelResult closed;
  closed.spec = LevelSpec::Closed(4);
  EXPECT_EQ(FullTable({closed}).rows()[0][2], "4");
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
  // Open-loop streams keep a frame in flight each: more of them than --max-inflight allows.
  LoadOptions streams = o;
  streams.streaming = true;
  streams.max_inflight = 2;
  absl::StatusOr<LevelResult> r =
      RunLevel(*conn, OneRequest(), LevelSpec::Open(5, "constant", 3), streams);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("--max-inflight 2"), std::string::npos) << r.status();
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

// The budget is taken and counted outstanding in one step: the level cannot end between
// the last take and its send, one request short.
TEST(RunLevel, ClosedLoopSendsExactlyTheRequestBound) {
  auto conn = DeadConnection();
  LoadOptions o = Short();
  o.max_duration_s = 10;
  for (int concurrency : {1, 3}) {
    o.max_requests = 25;
    absl::StatusOr<LevelResult> r =
        RunLevel(*conn, OneRequest(), LevelSpec::Closed(concurrency), o);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->sent, 25) << "concurrency " << concurrency;
  }
}

// An open-loop stream that cannot open is retried and its failures counted: it used to
// stop silently, and every window read 0 requests, 0 errors.
TEST(RunLevel, OpenLoopStreamsThatFailAreCountedAndReopened) {
  auto conn = DeadConnection();
  LoadOptions o = Short();
  o.streaming = true;
  absl::StatusOr<LevelResult> r =
      RunLevel(*conn, OneRequest(), LevelSpec::Open(20, "constant", 2), o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
  EXPECT_EQ(r->summary.ok, 0);
  // Two streams, one attempt each per 100 ms pause, over three 0.2 s windows.
  EXPECT_GE(r->summary.errors.count("UNAVAILABLE"), 1u);
  EXPECT_GE(r->summary.errors.at("UNAVAILABLE"), 4);
}

// A loopback port whose kernel accepts connections that nobody ever speaks HTTP/2 on:
// calls to it wait for the connection (gRPC's connect timeout is 20 s) until cancelled.
class SilentListener {
 public:
  SilentListener() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t n = sizeof(a);
    if (bind(fd_, reinterpret_cast<sockaddr*>(&a), n) == 0 && listen(fd_, 64) == 0 &&
        getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n) == 0) {
      port_ = ntohs(a.sin_port);
    }
  }
  ~SilentListener() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

// Closed-loop calls still out when the level ends are cancelled after the drain, as the
// open loop's are, instead of holding the level until they give up by themselves.
TEST(RunLevel, ClosedLoopCancelsTheCallsLeftAtTheEnd) {
  SilentListener silent;
  ASSERT_GT(silent.port(), 0);
  auto conn = ConnectionTo("127.0.0.1:" + std::to_string(silent.port()));
  absl::StatusOr<LevelResult> r = RunLevel(*conn, OneRequest(), LevelSpec::Closed(2), Short());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
  EXPECT_EQ(r->summary.ok, 0);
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

// An open-loop stream that breaks with as many frames pending as it may have is reopened:
// its writer used to wait for room that never came, silent for the rest of the level.
TEST(RunLevel, OpenLoopStreamThatBreaksWithFramesPendingIsReopened) {
  using Server = testing::MisbehavingStreamServer;
  Server server(Server::Behaviour::kBreakWithFramesPending, /*break_after=*/4);
  auto conn = ConnectionTo(server.target());
  LoadOptions o = Short();
  o.streaming = true;
  o.max_inflight = 4;  // one stream: at most 4 frames pending
  absl::StatusOr<LevelResult> r =
      RunLevel(*conn, OneRequest(), LevelSpec::Open(100, "constant", 1), o);
  ASSERT_TRUE(r.ok()) << r.status();
  // 4 frames at 100/s, then a 100 ms pause per stream: several streams in the 1 s level.
  EXPECT_GE(server.streams(), 3);
  EXPECT_GE(r->summary.errors.count("UNAVAILABLE"), 1u);
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
}

// A short closed-loop level of two streams against `server`.
absl::StatusOr<LevelResult> ClosedLoopStreamsOn(const testing::MisbehavingStreamServer& server) {
  auto conn = ConnectionTo(server.target());
  LoadOptions o = Short();
  o.streaming = true;
  return RunLevel(*conn, OneRequest(), LevelSpec::Closed(2), o);
}

// A closed-loop stream that the server keeps open after the client's half-close is
// cancelled at the end: Finish waited for it out of Stop's reach, and the level hung.
TEST(RunLevel, ClosedLoopStreamHeldOpenByTheServerIsCancelledAtTheEnd) {
  using Server = testing::MisbehavingStreamServer;
  Server server(Server::Behaviour::kAnswerButNeverClose);
  absl::StatusOr<LevelResult> r = ClosedLoopStreamsOn(server);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GT(r->summary.ok, 0);
  EXPECT_LE(r->elapsed_s, 1.0 + 1.0 + 0.5);
}

// A closed-loop stream pairs each frame with the answer carrying its sequence: messages
// for no frame of ours are passed over, not taken as the frame's answer (paired by order,
// every frame here was an INTERNAL error), and the one after the half-close is read
// before Finish.
TEST(RunLevel, ClosedLoopStreamPairsAnswersBySequence) {
  using Server = testing::MisbehavingStreamServer;
  Server server(Server::Behaviour::kStrayBeforeAnswer);
  absl::StatusOr<LevelResult> r = ClosedLoopStreamsOn(server);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GT(r->summary.ok, 0);
  EXPECT_TRUE(r->summary.errors.empty());
  EXPECT_EQ(server.streams(), 2);  // one per worker: no stream broke
}

}  // namespace
}  // namespace potamoi::client::bench
