// The daemon binaries as subprocesses on loopback: health, SIGTERM drain and exit code,
// a real Prometheus server scraping /metrics (skipped if Debian's `prometheus` binary is
// missing), and potamoi-server with the real engine on a tiny model exported by
// tools/reference/export.py (skipped until the engine and the exporter exist).
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/integration/server_harness.h"

namespace potamoi::testing {
namespace {

namespace fs = std::filesystem;

// `unchecked` holds a target with `t`'s box whose score times `factor` is `t`'s: the one a
// prompt check lowered to `t`.
bool HasScaledTwin(const v1::GroundResponse& unchecked, const v1::Target& t, float factor) {
  return std::any_of(unchecked.targets().begin(), unchecked.targets().end(),
                     [&](const v1::Target& u) {
                       return u.box().x1() == t.box().x1() && u.box().y2() == t.box().y2() &&
                              std::abs(u.score() * factor - t.score()) <= 1e-6f * u.score();
                     });
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v == nullptr ? "" : v;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A child process with stdout+stderr in a log file; killed (SIGKILL) if still running at
// destruction.
class Process {
 public:
  Process(const std::vector<std::string>& argv, const std::string& log) : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Process() {
    if (pid_ > 0 && !exit_code_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  void Signal(int sig) { kill(pid_, sig); }
  // The exit code (or 128 + signal) once it ends within `timeout`; nullopt if not.
  std::optional<int> Wait(absl::Duration timeout) {
    WaitFor(
        [&] {
          int status = 0;
          if (waitpid(pid_, &status, WNOHANG) == pid_) {
            exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
          }
          return exit_code_.has_value();
        },
        timeout);
    return exit_code_;
  }
  std::string log() const { return ReadFile(log_); }
  // The number after `prefix` in the log, waiting for it to appear.
  int LoggedPort(const std::string& prefix, absl::Duration timeout = absl::Seconds(60)) {
    int port = 0;
    const std::regex re(prefix + " ([0-9]+)");
    WaitFor(
        [&] {
          std::smatch m;
          const std::string text = log();
          if (std::regex_search(text, m, re)) port = std::stoi(m[1]);
          return port > 0 || Wait(absl::ZeroDuration()).has_value();
        },
        timeout);
    return port;
  }

 private:
  pid_t pid_ = -1;
  std::string log_;
  std::optional<int> exit_code_;
};

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

std::shared_ptr<grpc::Channel> Channel(int port) {
  return grpc::CreateChannel("127.0.0.1:" + std::to_string(port),
                             grpc::InsecureChannelCredentials());
}

struct Daemon {
  std::unique_ptr<Process> process;
  int grpc_port = 0, metrics_port = 0;
};

Daemon StartDaemon(const std::string& binary, const std::string& model,
                   const std::vector<std::string>& extra, const std::string& dir) {
  std::vector<std::string> argv = {binary,        "--listen", "127.0.0.1:0", "--metrics-listen",
                                   "127.0.0.1:0", "--model",  model};
  argv.insert(argv.end(), extra.begin(), extra.end());
  Daemon d;
  d.process = std::make_unique<Process>(argv, dir + "/daemon.log");
  d.metrics_port = d.process->LoggedPort("metrics listening on port");
  d.grpc_port = d.process->LoggedPort("grpc listening on port");
  return d;
}

TEST(ServerProcess, HelpAndBadModelExitCodes) {
  const std::string bin = Env("POTAMOI_SERVER_FAKE");
  ASSERT_FALSE(bin.empty());
  const std::string dir = TempDir("process-exit");
  Process help({bin, "--help"}, dir + "/help.log");
  EXPECT_EQ(help.Wait(absl::Seconds(30)), 0);
  EXPECT_THAT(help.log(), ::testing::HasSubstr("POTAMOI_MAX_RECEIVE_MESSAGE_BYTES"));
  Process bad({bin, "--listen", "127.0.0.1:0", "--metrics-listen", "", "--model", "bogus"},
              dir + "/bad.log");
  EXPECT_EQ(bad.Wait(absl::Seconds(30)), 1);
  EXPECT_THAT(bad.log(), ::testing::HasSubstr("--model must be"));
}

TEST(ServerProcess, HealthServingThenSigtermDrainsAndExitsZero) {
  const std::string dir = TempDir("process-drain");
  Daemon d = StartDaemon(Env("POTAMOI_SERVER_FAKE"), "fake:batch_ms=400",
                         {"--shutdown-grace-ms", "10000", "--max-batch-size", "2"}, dir);
  ASSERT_GT(d.grpc_port, 0) << d.process->log();
  ASSERT_TRUE(WaitFor([&] { return HealthStatus(Channel(d.grpc_port)) == 1; }));
  auto stub = v1::Grounding::NewStub(Channel(d.grpc_port));
  std::vector<std::unique_ptr<AsyncGround>> calls;
  for (int i = 0; i < 4; ++i) {
    calls.push_back(std::make_unique<AsyncGround>());
    calls.back()->request = RawRequest();
    calls.back()->Start(*stub);
  }
  ASSERT_TRUE(WaitFor([&] {
    auto r = HttpGet(d.metrics_port, "/metrics");
    return r.ok() && MetricValue(r->body, "potamoi_requests_in_flight{method=\"Ground\"}") == 4;
  }));
  d.process->Signal(SIGTERM);
  for (auto& c : calls) {
    ASSERT_TRUE(c->Wait());
    EXPECT_TRUE(c->status.ok()) << "drained, not dropped: " << c->status.error_message();
  }
  EXPECT_EQ(d.process->Wait(absl::Seconds(15)), 0) << d.process->log();
  EXPECT_THAT(d.process->log(), ::testing::HasSubstr("shut down cleanly"));
}

// A second signal during a long drain ends the daemon at once (128 + the signal, as if it
// had not been caught), instead of staying pending until the drain is over.
TEST(ServerProcess, SecondSignalDuringTheDrainExitsAtOnce) {
  const std::string dir = TempDir("process-second-signal");
  Daemon d = StartDaemon(Env("POTAMOI_SERVER_FAKE"), "fake:batch_ms=60000",
                         {"--shutdown-grace-ms", "60000"}, dir);
  ASSERT_GT(d.grpc_port, 0) << d.process->log();
  ASSERT_TRUE(WaitFor([&] { return HealthStatus(Channel(d.grpc_port)) == 1; }));
  auto stub = v1::Grounding::NewStub(Channel(d.grpc_port));
  AsyncGround held;  // keeps the drain waiting for a minute
  held.request = RawRequest();
  held.Start(*stub);
  ASSERT_TRUE(WaitFor([&] {
    auto r = HttpGet(d.metrics_port, "/metrics");
    return r.ok() && MetricValue(r->body, "potamoi_requests_in_flight{method=\"Ground\"}") == 1;
  }));
  d.process->Signal(SIGTERM);
  ASSERT_TRUE(WaitFor([&] { return d.process->log().find("shutting down") != std::string::npos; }))
      << d.process->log();
  EXPECT_FALSE(d.process->Wait(absl::Milliseconds(300)).has_value()) << "drains on the first";
  d.process->Signal(SIGINT);
  EXPECT_EQ(d.process->Wait(absl::Seconds(10)), 128 + SIGINT) << d.process->log();
  EXPECT_THAT(d.process->log(), ::testing::HasSubstr("received SIGINT during the drain"));
  EXPECT_TRUE(held.Wait());
  EXPECT_FALSE(held.status.ok());
}

// A SIGTERM while the model loads: the daemon finishes the load, skips warm-up, never
// says SERVING and exits 0 through the normal drain.
TEST(ServerProcess, SigtermDuringTheModelLoadExitsZeroWithoutServing) {
  const std::string dir = TempDir("process-load-stop");
  Daemon d = StartDaemon(Env("POTAMOI_SERVER_FAKE"), "fake:load_ms=1500", {}, dir);
  ASSERT_GT(d.grpc_port, 0) << d.process->log();
  EXPECT_EQ(HealthStatus(Channel(d.grpc_port)), 2) << "NOT_SERVING while loading";
  d.process->Signal(SIGTERM);
  EXPECT_EQ(d.process->Wait(absl::Seconds(30)), 0) << d.process->log();
  const std::string log = d.process->log();
  EXPECT_THAT(log, ::testing::HasSubstr("stop requested while loading the model"));
  EXPECT_THAT(log, ::testing::HasSubstr("shut down cleanly"));
  EXPECT_THAT(log, ::testing::Not(::testing::HasSubstr("serving model")));
}

TEST(ServerProcess, PrometheusScrapesTheDaemon) {
  const std::string prometheus = Env("POTAMOI_PROMETHEUS");
  if (prometheus.empty()) GTEST_SKIP() << "prometheus binary not installed";
  const std::string dir = TempDir("process-prometheus");
  Daemon d = StartDaemon(Env("POTAMOI_SERVER_FAKE"), "fake", {}, dir);
  ASSERT_GT(d.metrics_port, 0) << d.process->log();
  std::ofstream(dir + "/prometheus.yml")
      << "global:\n  scrape_interval: 1s\n  evaluation_interval: 1s\n"
      << "scrape_configs:\n  - job_name: potamoi\n    static_configs:\n"
      << "      - targets: ['127.0.0.1:" << d.metrics_port << "']\n";
  const int web_port = FreePort();
  Process prom({prometheus, "--config.file=" + dir + "/prometheus.yml",
                "--storage.tsdb.path=" + dir + "/data",
                "--web.listen-address=127.0.0.1:" + std::to_string(web_port)},
               dir + "/prometheus.log");
  auto query = [&](const std::string& q) -> std::string {
    auto r = HttpGet(web_port, "/api/v1/query?query=" + q);
    return r.ok() && r->status == 200 ? r->body : "";
  };
  // The answer looks like {"status":"success","data":{"resultType":"vector","result":
  // [{"metric":{...},"value":[1700000000.123,"1"]}]}}
  const std::regex one(R"("value":\[[0-9.]+,"1"\])");
  EXPECT_TRUE(WaitFor([&] { return std::regex_search(query("up"), one); }, absl::Seconds(60)))
      << "up != 1; prometheus log:\n"
      << prom.log();
  EXPECT_TRUE(WaitFor([&] { return std::regex_search(query("potamoi_model_ready"), one); },
                      absl::Seconds(30)));
  const std::string macs = query("potamoi_model_macs_per_sample");
  EXPECT_THAT(macs, ::testing::HasSubstr("\"2000000000\""));
  prom.Signal(SIGTERM);
  prom.Wait(absl::Seconds(20));
  d.process->Signal(SIGTERM);
  EXPECT_EQ(d.process->Wait(absl::Seconds(15)), 0);
}

TEST(ServerProcess, RealEngineOnTinyModel) {
  const std::string bin = Env("POTAMOI_SERVER");
  if (bin.empty()) GTEST_SKIP() << "potamoi-server not built yet (no engine target)";
  const std::string source = Env("POTAMOI_SOURCE_DIR");
  const std::string dir = TempDir("process-engine");
  const std::string model = dir + "/tiny.safetensors";
  const std::string export_cmd = "/usr/bin/python3 " + source +
                                 "/tools/reference/export.py --config tiny --random-init "
                                 "--seed 1 --out " +
                                 model + " > " + dir + "/export.log 2>&1";
  if (std::system(export_cmd.c_str()) != 0 || !fs::exists(model)) {
    FAIL() << "tools/reference/export.py could not export the tiny model:\n"
           << ReadFile(dir + "/export.log");
  }
  // A batch waits up to 200 ms to fill, so that the six concurrent calls below batch.
  Daemon d = StartDaemon(
      bin, model,
      {"--max-batch-size", "4", "--max-queue-size", "16", "--max-queue-delay-us", "200000"}, dir);
  ASSERT_GT(d.grpc_port, 0) << d.process->log();
  bool exited = false;
  ASSERT_TRUE(WaitFor(
      [&] {
        exited = d.process->Wait(absl::ZeroDuration()).has_value();
        return exited || HealthStatus(Channel(d.grpc_port)) == 1;
      },
      absl::Seconds(120)));
  ASSERT_FALSE(exited) << "potamoi-server died while loading the model:\n" << d.process->log();
  auto stub = v1::Grounding::NewStub(Channel(d.grpc_port));
  {
    grpc::ClientContext ctx;
    v1::ModelInfo info;
    ASSERT_TRUE(stub->GetModelInfo(&ctx, {}, &info).ok());
    EXPECT_GT(info.macs_per_sample(), 0u);
    EXPECT_EQ(info.max_batch_size(), 4u);
    EXPECT_GT(info.nms_iou_threshold(), 0.f);  // the model's, from its config
    EXPECT_LE(info.nms_iou_threshold(), 1.f);
    EXPECT_GT(info.score_threshold(), 0.f);
    EXPECT_LT(info.score_threshold(), 1.f);
  }
  std::vector<std::unique_ptr<AsyncGround>> calls;
  for (int i = 0; i < 6; ++i) {
    calls.push_back(std::make_unique<AsyncGround>());
    calls.back()->request = RawRequest(96, 64, "the ship on the left");
    calls.back()->Start(*stub);
  }
  uint32_t largest_batch = 0;
  for (auto& c : calls) {
    ASSERT_TRUE(c->Wait(absl::Seconds(120)));
    ASSERT_TRUE(c->status.ok()) << c->status.error_message();
    largest_batch = std::max(largest_batch, c->response.timings().batch_size());
    EXPECT_EQ(c->response.mask().width(), 96u);
  }
  EXPECT_GT(largest_batch, 1u) << "the real engine ran the concurrent calls one at a time";

  // The radar check over the wire: every box holds points at 20 m, so "within 1 meters"
  // lowers each one's score tenfold and marks it; RADAR_CHECK_OFF leaves them as they are.
  v1::GroundRequest radar = RawRequest(96, 64, "the ship within 1 meters");
  for (double k : {50.0, 0.0, 48.0, 0.0, 50.0, 32.0, 0.0, 0.0, 1.0})
    radar.mutable_calibration()->add_intrinsics(k);
  for (int i = 0; i < 16; ++i) radar.mutable_calibration()->add_radar_to_camera(i % 5 == 0);
  for (int gy = 0; gy < 24; ++gy) {
    for (int gx = 0; gx < 36; ++gx) {  // x, y, z, velocity, power: a wall of points at z = 20
      for (float v : {-17.5f + gx, -12.0f + gy, 20.0f, 1.0f, 10.0f})
        radar.mutable_radar()->add_packed(v);
    }
  }
  radar.mutable_options()->set_score_threshold(0.001f);
  radar.mutable_options()->set_mask_output(v1::MASK_OUTPUT_NONE);
  radar.mutable_options()->set_count_check(v1::COUNT_CHECK_OFF);  // "the ship": it would rank too
  const auto ground = [&](v1::RadarCheck check) {
    radar.mutable_options()->set_radar_check(check);
    grpc::ClientContext c;
    v1::GroundResponse r;
    EXPECT_TRUE(stub->Ground(&c, radar, &r).ok());
    return r;
  };
  const v1::GroundResponse checked = ground(v1::RADAR_CHECK_UNSPECIFIED);  // the default: on
  const v1::GroundResponse unchecked = ground(v1::RADAR_CHECK_OFF);
  int marked = 0;
  for (const v1::Target& t : unchecked.targets()) EXPECT_FALSE(t.radar_mismatch());
  for (const v1::Target& t : checked.targets()) {
    if (!t.radar_mismatch()) continue;
    ++marked;
    EXPECT_GT(t.radar_point_count(), 0u);
    EXPECT_TRUE(HasScaledTwin(unchecked, t, 0.1f))
        << "a marked target's score is not a tenth of its unchecked score";
  }
  EXPECT_GT(marked, 0) << "no box holds a radar point: the check was not exercised";
  auto scrape = HttpGet(d.metrics_port, "/metrics");
  ASSERT_TRUE(scrape.ok());
  // Every target lowered counts, also one cut at the threshold after it: at least `marked`.
  EXPECT_GE(MetricValue(scrape->body, "potamoi_radar_check_lowered_targets_total"), marked);

  // The position check over the wire: "on the right" of a 96 px wide frame lowers every
  // box whose centre is left of x = 64 tenfold and marks it; POSITION_CHECK_OFF does not.
  v1::GroundRequest right = RawRequest(96, 64, "the ship on the right");
  right.mutable_options()->set_score_threshold(0.001f);
  right.mutable_options()->set_mask_output(v1::MASK_OUTPUT_NONE);
  right.mutable_options()->set_count_check(v1::COUNT_CHECK_OFF);
  const auto ground_right = [&](v1::PositionCheck check) {
    right.mutable_options()->set_position_check(check);
    grpc::ClientContext c;
    v1::GroundResponse r;
    EXPECT_TRUE(stub->Ground(&c, right, &r).ok());
    return r;
  };
  const v1::GroundResponse placed = ground_right(v1::POSITION_CHECK_UNSPECIFIED);  // on
  const v1::GroundResponse unplaced = ground_right(v1::POSITION_CHECK_OFF);
  int misplaced = 0;
  for (const v1::Target& t : unplaced.targets()) EXPECT_FALSE(t.position_mismatch());
  for (const v1::Target& t : placed.targets()) {
    const bool left_of_right_third = t.box().x1() + t.box().x2() < 2 * 64.0f;
    EXPECT_EQ(t.position_mismatch(), left_of_right_third);
    if (!t.position_mismatch()) continue;
    ++misplaced;
    EXPECT_TRUE(HasScaledTwin(unplaced, t, 0.1f))
        << "a marked target's score is not a tenth of its unchecked score";
  }
  EXPECT_GT(misplaced, 0) << "no box left of the right third: the check was not exercised";
  scrape = HttpGet(d.metrics_port, "/metrics");
  ASSERT_TRUE(scrape.ok());
  EXPECT_GE(MetricValue(scrape->body, "potamoi_position_check_lowered_targets_total"), misplaced);

  // The colour check over the wire: "the red ship" on a grey frame with a red square on
  // the left and a blue one on the right lowers tenfold, and marks, the boxes that hold
  // clearly less red than the best candidates; COLOR_CHECK_OFF does not.
  v1::GroundRequest red = RawRequest(96, 64, "the red ship");
  std::string& pixels = *red.mutable_image()->mutable_raw()->mutable_pixels();
  for (int y = 16; y < 48; ++y) {
    for (int x = 0; x < 96; ++x) {
      const char* rgb = x >= 8 && x < 40    ? "\xc8\x28\x28"
                        : x >= 56 && x < 88 ? "\x1e\x55\xaa"
                                            : nullptr;
      if (rgb != nullptr) pixels.replace((static_cast<size_t>(y) * 96 + x) * 3, 3, rgb, 3);
    }
  }
  red.mutable_options()->set_score_threshold(0.001f);
  red.mutable_options()->set_mask_output(v1::MASK_OUTPUT_NONE);
  red.mutable_options()->set_count_check(v1::COUNT_CHECK_OFF);
  const auto ground_red = [&](v1::ColorCheck check) {
    red.mutable_options()->set_color_check(check);
    grpc::ClientContext c;
    v1::GroundResponse r;
    EXPECT_TRUE(stub->Ground(&c, red, &r).ok());
    return r;
  };
  const v1::GroundResponse colored = ground_red(v1::COLOR_CHECK_UNSPECIFIED);  // on
  const v1::GroundResponse uncolored = ground_red(v1::COLOR_CHECK_OFF);
  int other_colour = 0;
  for (const v1::Target& t : uncolored.targets()) EXPECT_FALSE(t.color_mismatch());
  for (const v1::Target& t : colored.targets()) {
    if (!t.color_mismatch()) continue;
    ++other_colour;
    EXPECT_TRUE(HasScaledTwin(uncolored, t, 0.1f))
        << "a marked target's score is not a tenth of its unchecked score";
  }
  EXPECT_GT(other_colour, 0) << "no box judged another colour: the check was not exercised";
  EXPECT_LT(other_colour, colored.targets_size()) << "every box judged another colour";
  scrape = HttpGet(d.metrics_port, "/metrics");
  ASSERT_TRUE(scrape.ok());
  EXPECT_GE(MetricValue(scrape->body, "potamoi_color_check_lowered_targets_total"), other_colour);

  // The count check over the wire: "the ship" names one, so every target after the best
  // gets half its score and is marked; COUNT_CHECK_OFF leaves them. "the ships" names no
  // number and changes nothing.
  v1::GroundRequest one = RawRequest(96, 64, "the ship");
  one.mutable_options()->set_score_threshold(0.001f);
  one.mutable_options()->set_mask_output(v1::MASK_OUTPUT_NONE);
  const auto ground_one = [&](v1::CountCheck check, const std::string& prompt) {
    one.mutable_options()->set_count_check(check);
    one.set_prompt(prompt);
    grpc::ClientContext c;
    v1::GroundResponse r;
    EXPECT_TRUE(stub->Ground(&c, one, &r).ok());
    return r;
  };
  const v1::GroundResponse counted = ground_one(v1::COUNT_CHECK_UNSPECIFIED, "the ship");  // on
  const v1::GroundResponse uncounted = ground_one(v1::COUNT_CHECK_OFF, "the ship");
  const v1::GroundResponse plural = ground_one(v1::COUNT_CHECK_ON, "the ships");
  ASSERT_GT(uncounted.targets_size(), 1) << "one target: the check has nothing to lower";
  EXPECT_FALSE(counted.targets(0).beyond_count());
  EXPECT_EQ(counted.targets(0).score(), uncounted.targets(0).score());
  int beyond = 0;
  for (int i = 1; i < counted.targets_size(); ++i) {
    const v1::Target& t = counted.targets(i);
    EXPECT_TRUE(t.beyond_count()) << i;
    beyond += t.beyond_count();
    EXPECT_TRUE(HasScaledTwin(uncounted, t, 0.5f))
        << "a target after the best does not have half its unchecked score";
  }
  for (const v1::Target& t : plural.targets()) EXPECT_FALSE(t.beyond_count());
  scrape = HttpGet(d.metrics_port, "/metrics");
  ASSERT_TRUE(scrape.ok());
  EXPECT_GE(MetricValue(scrape->body, "potamoi_count_check_lowered_targets_total"), beyond);

  grpc::ClientContext ctx;
  v1::GroundRequest bad = RawRequest();
  bad.mutable_image()->set_encoded("not an image");
  v1::GroundResponse resp;
  EXPECT_EQ(stub->Ground(&ctx, bad, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  d.process->Signal(SIGTERM);
  EXPECT_EQ(d.process->Wait(absl::Seconds(30)), 0) << d.process->log();
}

}  // namespace
}  // namespace potamoi::testing
