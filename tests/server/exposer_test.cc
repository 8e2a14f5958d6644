// The civetweb exposer over loopback, and `promtool check metrics` on a real scrape of
// every family the daemon registers.
#include "server/metrics/exposer.h"

#include <cstdio>
#include <cstdlib>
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
  metrics->PowerWatts("cpu_model").Set(12.5);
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
