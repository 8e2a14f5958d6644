// Test harness: the real daemon stack (metrics, power, pipeline, batcher, gRPC service,
// health, reflection) in this process on loopback, with the fake backend so timings can
// be held and released; plus client helpers. Ports are chosen by the kernel (":0").
#pragma once

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "potamoi/v1/grounding.grpc.pb.h"
#include "server/batcher/clock.h"
#include "server/metrics/exposer.h"
#include "server/metrics/metrics.h"
#include "server/metrics/text_serializer.h"
#include "server/power/power_monitor.h"
#include "server/service/grpc_server.h"
#include "server/service/inference_service.h"
#include "server/service/pipeline.h"
#include "server/testing/fake_backend.h"
#include "tests/server/http_get.h"
#include "tests/server/wait_for.h"

namespace potamoi::testing {

namespace v1 = ::potamoi::v1;
using server::FakeBackend;
using server::FakeBackendOptions;
using server::ServerConfig;

inline v1::GroundRequest RawRequest(int w = 32, int h = 24,
                                    const std::string& prompt = "the boat") {
  v1::GroundRequest r;
  v1::RawImage* raw = r.mutable_image()->mutable_raw();
  raw->set_width(w);
  raw->set_height(h);
  raw->set_format(v1::PIXEL_FORMAT_RGB8);
  raw->set_pixels(std::string(static_cast<size_t>(w) * h * 3, '\x40'));
  r.set_prompt(prompt);
  return r;
}

inline v1::Frame RawFrame(uint64_t sequence, int w = 16, int h = 12) {
  v1::Frame f;
  f.set_sequence(sequence);
  f.set_capture_time_us(1'700'000'000'000'000 + static_cast<int64_t>(sequence) * 100'000);
  *f.mutable_image() = RawRequest(w, h).image();
  return f;
}

// Real time plus an offset a test may move forward: the server then sees a request's
// deadline as nearer than the client does (the batcher's threaded mode needs a clock
// that tracks real time, so a FakeClock would not do).
class OffsetClock final : public server::batcher::Clock {
 public:
  absl::Time Now() const override { return absl::Now() + absl::Nanoseconds(offset_ns_.load()); }
  void Skip(absl::Duration d) { offset_ns_ += absl::ToInt64Nanoseconds(d); }

 private:
  std::atomic<int64_t> offset_ns_{0};
};

struct HarnessOptions {
  FakeBackendOptions backend;
  ServerConfig config;
  bool ready = true;  // load the "model" at once
  HarnessOptions() {
    config.listen = "127.0.0.1:0";
    backend.batch_ms = 2;
    backend.sample_ms = 0.2;
  }
};

class InProcessServer {
 public:
  explicit InProcessServer(HarnessOptions o = {}) : options_(std::move(o)) {
    metrics_ = std::make_shared<server::metrics::Metrics>();
    auto e = server::metrics::Exposer::Create("127.0.0.1:0");
    EXPECT_TRUE(e.ok()) << e.status();
    exposer_ = std::move(*e);
    exposer_->RegisterCollectable(metrics_);
    server::power::PowerOptions po;
    po.mode = "cpu_model";
    po.poll_interval = absl::Milliseconds(100);
    auto p = server::power::PowerMonitor::Create(
        po, [m = metrics_.get()](const auto& s) { server::RecordPowerSample(*m, s); });
    EXPECT_TRUE(p.ok()) << p.status();
    power_ = std::move(*p);
    options_.backend.max_batch_size = options_.config.max_batch_size;
    backend_ = std::make_unique<FakeBackend>(options_.backend);
    service_ = std::make_unique<server::GroundingService>(
        server::ServiceOptionsFrom(options_.config), metrics_.get(), &clock_);
    auto started = server::StartGrpcServer(options_.config, {service_.get()});
    EXPECT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    port_ = started->port;
    if (options_.ready) MakeReady();
  }

  ~InProcessServer() { Shutdown(absl::Seconds(5)); }

  void MakeReady() {
    auto p = server::InferencePipeline::Create(backend_.get(),
                                               server::PipelineOptionsFrom(options_.config),
                                               metrics_.get(), power_.get(), &clock_);
    ASSERT_TRUE(p.ok()) << p.status();
    pipeline_ = std::move(*p);
    service_->SetPipeline(pipeline_.get(), backend_->info());
    server::SetServing(server_.get(), true);
  }

  // The daemon's drain sequence, as in server/main.cc. A held backend is released first,
  // unless `release_backend` is false: then the grace can run out on held batches, and
  // the caller releases them from another thread (gRPC's Wait waits for their answers).
  void Shutdown(absl::Duration grace, bool release_backend = true) {
    if (server_ == nullptr) return;
    if (release_backend) backend_->Release();
    server::SetServing(server_.get(), false);
    service_->BeginShutdown(grace);
    server_->Shutdown(std::chrono::system_clock::now() + absl::ToChronoMilliseconds(grace));
    server_->Wait();
    if (pipeline_) pipeline_->Stop();
    power_->Stop();
    server_.reset();
  }

  std::shared_ptr<grpc::Channel> NewChannel() const {
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    return grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
  }
  std::unique_ptr<v1::Grounding::Stub> NewStub() const {
    return v1::Grounding::NewStub(NewChannel());
  }
  v1::Grounding::Stub& stub() {
    if (!stub_) stub_ = NewStub();
    return *stub_;
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  int metrics_port() const { return exposer_->GetListeningPorts().at(0); }
  FakeBackend& backend() { return *backend_; }
  server::metrics::Metrics& metrics() { return *metrics_; }
  server::InferencePipeline& pipeline() { return *pipeline_; }
  server::GroundingService& service() { return *service_; }
  grpc::Server* grpc_server() { return server_.get(); }

  OffsetClock& clock() { return clock_; }

  std::string Scrape() {
    auto r = HttpGet(metrics_port(), "/metrics");
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->body : "";
  }

 private:
  HarnessOptions options_;
  OffsetClock clock_;
  std::shared_ptr<server::metrics::Metrics> metrics_;
  std::unique_ptr<server::metrics::Exposer> exposer_;
  std::unique_ptr<server::power::PowerMonitor> power_;
  std::unique_ptr<FakeBackend> backend_;
  std::unique_ptr<server::GroundingService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<server::InferencePipeline> pipeline_;
  std::unique_ptr<v1::Grounding::Stub> stub_;
  int port_ = 0;
};

// One asynchronous Ground call (callback client API).
struct AsyncGround {
  grpc::ClientContext context;
  v1::GroundRequest request;
  v1::GroundResponse response;
  grpc::Status status;
  absl::Notification done;
  std::atomic<int> answers{0};
  bool started = false;

  // A test that stops early (a failed ASSERT) must not free the context of a call still
  // in flight.
  ~AsyncGround() {
    if (!started || done.HasBeenNotified()) return;
    context.TryCancel();
    done.WaitForNotification();
  }

  void Start(v1::Grounding::Stub& stub) {
    started = true;
    stub.async()->Ground(&context, &request, &response, [this](grpc::Status s) {
      status = std::move(s);
      answers.fetch_add(1);
      done.Notify();
    });
  }
  bool Wait(absl::Duration timeout = absl::Seconds(20)) {
    return done.WaitForNotificationWithTimeout(timeout);
  }
};

// The value of one sample line ("name{labels}") in a scrape; -1 when absent.
inline double MetricValue(const std::string& scrape, const std::string& series) {
  const std::string key = series + " ";
  size_t pos = 0;
  while ((pos = scrape.find(key, pos)) != std::string::npos) {
    if (pos == 0 || scrape[pos - 1] == '\n') return std::stod(scrape.substr(pos + key.size()));
    pos += key.size();
  }
  return -1;
}

// grpc.health.v1.Health/Check by hand: the request {service: ""} is empty, the answer's
// field 1 is the status (1 = SERVING, 2 = NOT_SERVING). Returns -1 on RPC failure.
inline int HealthStatus(const std::shared_ptr<grpc::Channel>& channel) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::ByteBuffer request, response;
  grpc::Slice empty("", 0);
  request = grpc::ByteBuffer(&empty, 1);
  absl::Notification done;
  grpc::Status status;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) {
                   status = std::move(s);
                   done.Notify();
                 });
  done.WaitForNotification();
  if (!status.ok()) return -1;
  std::vector<grpc::Slice> slices;
  if (!response.Dump(&slices).ok()) return -1;
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  if (bytes.empty()) return 0;  // UNKNOWN
  return bytes.size() >= 2 && bytes[0] == 0x08 ? bytes[1] : -1;
}

}  // namespace potamoi::testing
