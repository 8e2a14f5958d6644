// The civetweb exposer over loopback, and `promtool check metrics` on a real scrape of
// every family the daemon registers.
#include "server/metrics/exposer.h"

#include <civetweb.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/metrics/metrics.h"
#include "server/metrics/text_serializer.h"
#include "tests/server/http_get.h"

namespace potamoi::server::metrics {
namespace {

using ::testing::HasSubstr;

std::unique_ptr<Exposer> StartExposer() {
  auto e = Exposer::Create("127.0.0.1:0");
  EXPECT_TRUE(e.ok()) << e.status();
  return e.ok() ? std::move(*e) : nullptr;
}

TEST(Exposer, ServesRegisteredCollectables) {
  auto exposer = StartExposer();
  ASSERT_NE(exposer, nullptr);
  auto registry = std::make_shared<Registry>();
  BuildCounter().Name("t_total").Help("T.").Register(*registry).Add({}).Increment(5);
  exposer->RegisterCollectable(registry);
  const int port = exposer->GetListeningPorts().at(0);
  ASSERT_GT(port, 0);
  auto r = testing::HttpGet(port, "/metrics");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->status, 200);
  EXPECT_THAT(r->headers, HasSubstr("text/plain; version=0.0.4"));
  EXPECT_THAT(r->body, HasSubstr("t_total 5\n"));
  auto post = testing::HttpGet(port, "/metrics", "POST");
  ASSERT_TRUE(post.ok());
  EXPECT_EQ(post->status, 405);
  // civetweb routes by prefix; only the registered path answers.
  for (const char* path : {"/metrics/", "/metricsX", "/metrics/foo"}) {
    auto other = testing::HttpGet(port, path);
    ASSERT_TRUE(other.ok()) << path;
    EXPECT_EQ(other->status, 404) << path;
  }
}

// Clients that connect and never finish their request (idle keep-alives, a slow or
// hostile peer) do not hold off a scrape: each occupies one worker for at most the
// request timeout, and there are more workers than these eight.
TEST(Exposer, IdleConnectionsDoNotBlockAScrape) {
  auto exposer = StartExposer();
  ASSERT_NE(exposer, nullptr);
  auto registry = std::make_shared<Registry>();
  BuildCounter().Name("t_total").Help("T.").Register(*registry).Add({}).Increment(1);
  exposer->RegisterCollectable(registry);
  const int port = exposer->GetListeningPorts().at(0);
  std::vector<int> idle;
  for (int i = 0; i < 8; ++i) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    const std::string partial = "GET /metrics HTTP/1.1\r\n";
    ASSERT_EQ(send(fd, partial.data(), partial.size(), 0), static_cast<ssize_t>(partial.size()));
    idle.push_back(fd);
  }
  auto r = testing::HttpGet(port, "/metrics");  // gives up after 10 s without an answer
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->status, 200);
  for (int fd : idle) close(fd);
}

TEST(Exposer, SkipsExpiredCollectables) {
  auto exposer = StartExposer();
  ASSERT_NE(exposer, nullptr);
  {
    auto registry = std::make_shared<Registry>();
    BuildCounter().Name("gone_total").Help("G.").Register(*registry).Add({});
    exposer->RegisterCollectable(registry);
  }
  auto r = testing::HttpGet(exposer->GetListeningPorts().at(0), "/metrics");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "");
}

TEST(Exposer, ReportsBindFailure) {
  auto first = StartExposer();
  ASSERT_NE(first, nullptr);
  const std::string taken = "127.0.0.1:" + std::to_string(first->GetListeningPorts().at(0));
  auto second = Exposer::Create(taken);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
}

TEST(Exposer, ServesAndStopsOnAnotherLoopbackAddress) {
  auto exposer = Exposer::Create("127.0.0.2:0");
  ASSERT_TRUE(exposer.ok()) << exposer.status();
  auto registry = std::make_shared<Registry>();
  BuildCounter().Name("t_total").Help("T.").Register(*registry).Add({}).Increment(2);
  (*exposer)->RegisterCollectable(registry);
  const int port = (*exposer)->GetListeningPorts().at(0);
  auto r = testing::HttpGet(port, "/metrics", "GET", "127.0.0.2");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->body, HasSubstr("t_total 2\n"));
  const std::vector<KnockTarget> targets = ShutdownKnockTargets("127.0.0.2:0", {port});
  ASSERT_EQ(targets.size(), 1u);
  EXPECT_EQ(targets[0].host, "127.0.0.2");  // not 127.0.0.1, where nothing listens
  EXPECT_EQ(targets[0].port, port);
}

// IPv6 loopback: served, and stopped by a knock on ::1. Skipped where civetweb is built
// without IPv6 (Debian 12's is: mg_check_feature(8) == 0) or the host has no ::1.
TEST(Exposer, ServesAndStopsOnIpv6Loopback) {
  if (mg_check_feature(8) == 0) {
    auto refused = Exposer::Create("[::1]:0");
    EXPECT_THAT(refused.status().message(), HasSubstr("built without IPv6"));
    GTEST_SKIP() << "civetweb built without IPv6";
  }
  auto exposer = Exposer::Create("[::1]:0");
  if (!exposer.ok()) GTEST_SKIP() << "no IPv6 loopback here: " << exposer.status();
  const int port = (*exposer)->GetListeningPorts().at(0);
  const std::vector<KnockTarget> targets = ShutdownKnockTargets("[::1]:0", {port});
  ASSERT_EQ(targets.size(), 1u);
  EXPECT_EQ(targets[0].host, "::1");
  const int fd = socket(AF_INET6, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in6 addr{};
  addr.sin6_family = AF_INET6;
  addr.sin6_port = htons(static_cast<uint16_t>(port));
  addr.sin6_addr = in6addr_loopback;
  EXPECT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0) << strerror(errno);
  close(fd);
}

// The shutdown knock goes where each entry listens; wildcard binds get their loopback.
TEST(Exposer, ShutdownKnockTargetsFollowTheBindAddress) {
  struct Case {
    std::string bind;
    std::vector<int> ports;
    std::vector<std::string> hosts;
  };
  const std::vector<Case> cases = {
      {"127.0.0.1:9464", {9464}, {"127.0.0.1"}},
      {"10.1.2.3:9464", {9464}, {"10.1.2.3"}},
      {"9464", {9464}, {"127.0.0.1"}},
      {"0.0.0.0:9464", {9464}, {"127.0.0.1"}},
      {"+9464", {9464}, {"127.0.0.1"}},
      {"[::1]:0", {40000}, {"::1"}},
      {"[::]:9464", {9464}, {"::1"}},
      {"[fd00::5]:9464", {9464}, {"fd00::5"}},
      {"127.0.0.2:9464, [::1]:9465", {9464, 9465}, {"127.0.0.2", "::1"}},
      {"127.0.0.2:9464,[::1]:9465", {9464}, {"127.0.0.2"}},  // second entry not bound
  };
  for (const Case& c : cases) {
    const std::vector<KnockTarget> targets = ShutdownKnockTargets(c.bind, c.ports);
    ASSERT_EQ(targets.size(), c.hosts.size()) << c.bind;
    for (size_t i = 0; i < targets.size(); ++i) {
      EXPECT_EQ(targets[i].host, c.hosts[i]) << c.bind;
      EXPECT_EQ(targets[i].port, c.ports[i]) << c.bind;
    }
  }
}

// Every family of the daemon, with a member of each label set observed, must pass
// promtool's lint.
TEST(Exposer, ScrapePassesPromtoolCheckMetrics) {
  const char* promtool = std::getenv("POTAMOI_PROMTOOL");
  if (promtool == nullptr || *promtool == '\0') GTEST_SKIP() << "promtool not installed";
  auto metrics = std::make_shared<Metrics>();
  metrics->Requests(Method::kGround, 0).Increment();
  metrics->Requests(Method::kGroundStream, 4).Increment();
  metrics->StreamFrames(0).Increment();
  metrics->request_duration(Method::kGround).Observe(0.012);
  metrics->batch_size().Observe(4);
  metrics->SetPowerWatts("cpu_model", 12.5);
  metrics->EnergyJoules("cpu_model").Increment(3);
  metrics->ModelInfo("tiny", "0.1").Set(1);
  auto exposer = StartExposer();
  ASSERT_NE(exposer, nullptr);
  exposer->RegisterCollectable(metrics);
  auto r = testing::HttpGet(exposer->GetListeningPorts().at(0), "/metrics");
  ASSERT_TRUE(r.ok()) << r.status();
  const std::string path = ::testing::TempDir() + "/scrape.prom";
  std::ofstream(path) << r->body;
  const std::string cmd = std::string(promtool) + " check metrics < " + path + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof(buf), pipe) != nullptr) out += buf;
  const int rc = pclose(pipe);
  EXPECT_EQ(rc, 0) << "promtool says:\n" << out << "\nscrape:\n" << r->body;
  EXPECT_EQ(out, "") << "promtool lint warnings";
}

}  // namespace
}  // namespace potamoi::server::metrics
