// The daemon stack over loopback gRPC with the fake backend: unary and stream answers,
// ordering and drop policies, batching under concurrency, overload, deadlines,
// cancellation, bad inputs, auth, health, drain, and /metrics agreeing with what was sent.
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "grpc/support/time.h"
#include "gtest/gtest.h"
#include "tests/integration/server_harness.h"

namespace potamoi::testing {
namespace {

using ::testing::HasSubstr;
using Code = grpc::StatusCode;

// The first bytes of a PNG: signature and an IHDR chunk declaring width x height (no
// pixel data; the server reads only the header before queueing).
std::string PngHeader(uint32_t width, uint32_t height) {
  std::string png = "\x89PNG\r\n\x1a\n";
  png += std::string("\0\0\0\x0dIHDR", 8);
  for (uint32_t v : {width, height}) {
    for (int shift = 24; shift >= 0; shift -= 8) png += static_cast<char>((v >> shift) & 0xff);
  }
  png += std::string("\x08\x02\0\0\0\0\0\0\0", 9);  // depth, colour type, ..., CRC
  return png;
}

TEST(ServerE2E, UnaryGroundAnswersWithTimings) {
  InProcessServer s;
  grpc::ClientContext ctx;
  v1::GroundRequest req = RawRequest(64, 48);
  req.set_request_id("req-42");
  v1::GroundResponse resp;
  grpc::Status status = s.stub().Ground(&ctx, req, &resp);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(resp.request_id(), "req-42");
  EXPECT_EQ(resp.model_version(), "fake-1");
  ASSERT_EQ(resp.targets_size(), 1);
  EXPECT_FLOAT_EQ(resp.targets(0).box().x2(), 48);
  EXPECT_EQ(resp.mask().height(), 48u);
  EXPECT_EQ(resp.timings().batch_size(), 1u);
  EXPECT_GT(resp.timings().total_ms(), 0);
  EXPECT_GE(resp.timings().total_ms(), resp.timings().inference_ms());
  EXPECT_GT(resp.energy_joules(), 0) << "cpu_model attributes energy to the batch";
}

TEST(ServerE2E, GetModelInfo) {
  HarnessOptions o;
  o.config.max_batch_size = 6;
  o.config.max_queue_size = 16;
  InProcessServer s(o);
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(s.stub().GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info).ok());
  EXPECT_EQ(info.name(), "fake");
  EXPECT_EQ(info.max_batch_size(), 6u);
  EXPECT_EQ(info.macs_per_sample(), 2'000'000'000u);
  EXPECT_EQ(info.modules_size(), 2);
}

TEST(ServerE2E, BadInputsAnswerInvalidArgumentWithMessage) {
  HarnessOptions o;
  o.config.max_image_pixels = 10'000;
  o.config.max_radar_points = 3;
  InProcessServer s(o);
  struct Case {
    const char* name;
    std::function<void(v1::GroundRequest&)> mutate;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"no image", [](auto& r) { r.clear_image(); }, "set either image.encoded or image.raw"},
      {"short pixels", [](auto& r) { r.mutable_image()->mutable_raw()->set_pixels("abc"); },
       "expected 32 * 24 * 3 = 2304 bytes, got 3"},
      {"no format",
       [](auto& r) { r.mutable_image()->mutable_raw()->set_format(v1::PIXEL_FORMAT_UNSPECIFIED); },
       "image.raw.format"},
      {"corrupt encoded", [](auto& r) { r.mutable_image()->set_encoded("definitely not a png"); },
       "not a PNG or JPEG"},
      {"encoded header declares too many pixels",
       [](auto& r) { r.mutable_image()->set_encoded(PngHeader(1000, 1000)); },
       "image.encoded: 1000 x 1000 = 1000000 pixels (from the file's header) exceeds the limit "
       "of 10000"},
      {"truncated PNG header",
       [](auto& r) { r.mutable_image()->set_encoded(PngHeader(10, 10).substr(0, 20)); },
       "image.encoded: PNG without a readable IHDR header"},
      {"empty prompt", [](auto& r) { r.set_prompt("  "); }, "prompt"},
      {"request_id with a space", [](auto& r) { r.set_request_id("abc def"); },
       "request_id: only printable ASCII without spaces is allowed, got byte 0x20"},
      {"request_id too long", [](auto& r) { r.set_request_id(std::string(129, 'a')); },
       "request_id: 129 bytes, more than the 128 allowed"},
      // Blank to the model's normaliser too: U+3000, vertical tab, U+00A0, U+001F.
      {"prompt of other spaces and control characters",
       [](auto& r) { r.set_prompt("\xe3\x80\x80\x0b\xc2\xa0\x1f"); },
       "prompt: must contain some text, got only spaces, control or combining characters"},
      {"too many pixels", [](auto& r) { r = RawRequest(200, 100); }, "exceeds the limit of 10000"},
      {"dimensions whose product overflows int64",
       [](auto& r) {
         r.mutable_image()->mutable_raw()->set_width(4294967295u);
         r.mutable_image()->mutable_raw()->set_height(4294967295u);
       },
       "image.raw: 4294967295 x 4294967295 has a side longer than 16384 pixels"},
      {"one long side within the pixel limit",
       [](auto& r) {
         r.mutable_image()->mutable_raw()->set_width(1);
         r.mutable_image()->mutable_raw()->set_height(16385);
       },
       "image.raw: 1 x 16385 has a side longer than 16384 pixels"},
      {"encoded header with one long side",
       [](auto& r) { r.mutable_image()->set_encoded(PngHeader(16385, 1)); },
       "image.encoded: 16385 x 1 (from the file's header) has a side longer than 16384 pixels"},
      {"radar stride",
       [](auto& r) {
         for (int i = 0; i < 7; ++i) r.mutable_radar()->add_packed(1);
       },
       "not a multiple of 5"},
      {"too many radar points",
       [](auto& r) {
         for (int i = 0; i < 20; ++i) r.mutable_radar()->add_packed(1);
       },
       "radar.packed: 4 points exceeds the limit of 3"},
      {"radar without calibration",
       [](auto& r) {
         for (int i = 0; i < 5; ++i) r.mutable_radar()->add_packed(1);
       },
       "calibration: required"},
      {"singular intrinsics",
       [](auto& r) {
         for (int i = 0; i < 9; ++i) r.mutable_calibration()->add_intrinsics(0);
         for (int i = 0; i < 16; ++i) r.mutable_calibration()->add_radar_to_camera(i % 5 == 0);
       },
       "calibration.intrinsics: K (3x3) is singular"},
      {"short radar_to_camera",
       [](auto& r) {
         for (int i = 0; i < 9; ++i) r.mutable_calibration()->add_intrinsics(i % 4 == 0);
         for (int i = 0; i < 12; ++i) r.mutable_calibration()->add_radar_to_camera(i % 5 == 0);
       },
       "calibration.radar_to_camera: expected 16 (4x4) values, got 12"},
      {"bad threshold", [](auto& r) { r.mutable_options()->set_score_threshold(1.5); },
       "options.score_threshold"},
      {"bad mask threshold", [](auto& r) { r.mutable_options()->set_mask_threshold(1); },
       "options.mask_threshold"},
      // Bounds the work one answer can cause (every anchor's box and a mask for each).
      {"more targets than an answer may have",
       [](auto& r) { r.mutable_options()->set_max_targets(301); },
       "options.max_targets: expected 0 (100) or at most 300, got 301"},
      {"unknown pixel format",
       [](auto& r) {
         r.mutable_image()->mutable_raw()->set_format(static_cast<v1::PixelFormat>(7));
       },
       "got unknown value 7"},
      {"unknown mask output",
       [](auto& r) { r.mutable_options()->set_mask_output(static_cast<v1::MaskOutput>(9)); },
       "options.mask_output: unknown value 9"},
      {"unknown radar region",
       [](auto& r) { r.mutable_options()->set_radar_region(static_cast<v1::RadarRegion>(7)); },
       "options.radar_region: unknown value 7"},
      {"unknown radar check",
       [](auto& r) { r.mutable_options()->set_radar_check(static_cast<v1::RadarCheck>(5)); },
       "options.radar_check: unknown value 5"},
      {"unknown position check",
       [](auto& r) { r.mutable_options()->set_position_check(static_cast<v1::PositionCheck>(3)); },
       "options.position_check: unknown value 3 (expected POSITION_CHECK_ON or "
       "POSITION_CHECK_OFF)"},
      {"unknown color check",
       [](auto& r) { r.mutable_options()->set_color_check(static_cast<v1::ColorCheck>(3)); },
       "options.color_check: unknown value 3 (expected COLOR_CHECK_ON or COLOR_CHECK_OFF)"},
      {"unknown count check",
       [](auto& r) { r.mutable_options()->set_count_check(static_cast<v1::CountCheck>(3)); },
       "options.count_check: unknown value 3 (expected COUNT_CHECK_ON or COUNT_CHECK_OFF)"},
      {"unknown nested suppression",
       [](auto& r) {
         r.mutable_options()->set_nested_suppression(static_cast<v1::NestedSuppression>(3));
       },
       "options.nested_suppression: unknown value 3 (expected NESTED_SUPPRESSION_ON or "
       "NESTED_SUPPRESSION_OFF)"},
  };
  for (const Case& c : cases) {
    v1::GroundRequest req = RawRequest();
    c.mutate(req);
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    grpc::Status status = s.stub().Ground(&ctx, req, &resp);
    EXPECT_EQ(status.error_code(), Code::INVALID_ARGUMENT) << c.name;
    EXPECT_THAT(status.error_message(), HasSubstr(c.message)) << c.name;
  }
  const std::string scrape = s.Scrape();
  EXPECT_EQ(
      MetricValue(scrape, "potamoi_requests_total{code=\"INVALID_ARGUMENT\",method=\"Ground\"}"),
      cases.size());
}

TEST(ServerE2E, MessagesAboveFourMebibytesAreAccepted) {
  InProcessServer s;
  grpc::ClientContext ctx;
  v1::GroundResponse resp;
  v1::GroundRequest req = RawRequest(1600, 1200);  // 5.76 MB of pixels
  grpc::Status status = s.stub().Ground(&ctx, req, &resp);
  EXPECT_TRUE(status.ok()) << status.error_message();
}

TEST(ServerE2E, BatchesFormUnderConcurrency) {
  HarnessOptions o;
  o.config.max_batch_size = 8;
  o.config.max_queue_delay_us = 1000;
  InProcessServer s(o);
  s.backend().Hold();
  AsyncGround first;
  first.request = RawRequest();
  first.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);  // the only instance is now busy
  std::vector<std::unique_ptr<AsyncGround>> calls;
  for (int i = 0; i < 6; ++i) {
    calls.push_back(std::make_unique<AsyncGround>());
    calls.back()->request = RawRequest();
    calls.back()->Start(s.stub());
  }
  // Prepared and queued, not only submitted: a call still preparing at Release() would
  // miss the batch (seen on a loaded CI machine).
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().BatchQueueDepth() == 6; }));
  s.backend().Release();
  ASSERT_TRUE(first.Wait());
  EXPECT_EQ(first.response.timings().batch_size(), 1u);
  for (auto& c : calls) {
    ASSERT_TRUE(c->Wait());
    EXPECT_TRUE(c->status.ok()) << c->status.error_message();
    EXPECT_EQ(c->response.timings().batch_size(), 6u) << "queued while the instance was busy";
  }
  const std::string scrape = s.Scrape();
  EXPECT_EQ(MetricValue(scrape, "potamoi_batch_size_count"), 2);
  EXPECT_EQ(MetricValue(scrape, "potamoi_batch_size_sum"), 7);
  EXPECT_EQ(MetricValue(scrape, "potamoi_batch_size_bucket{le=\"4\"}"), 1);
  EXPECT_EQ(MetricValue(scrape, "potamoi_batch_size_bucket{le=\"6\"}"), 2);
}

TEST(ServerE2E, OverloadAnswersResourceExhaustedAndServerStaysUp) {
  HarnessOptions o;
  o.config.max_batch_size = 2;
  o.config.max_queue_size = 4;
  o.config.prep_queue_size = 2;
  o.config.prep_threads = 1;
  InProcessServer s(o);
  s.backend().Hold();
  std::vector<std::unique_ptr<AsyncGround>> calls;
  for (int i = 0; i < 40; ++i) {
    calls.push_back(std::make_unique<AsyncGround>());
    calls.back()->request = RawRequest();
    calls.back()->Start(s.stub());
  }
  // Everything that can be refused has been refused before the backend moves.
  ASSERT_TRUE(WaitFor([&] {
    int answered = 0;
    for (auto& c : calls) answered += c->answers.load();
    return answered + static_cast<int>(s.pipeline().InFlightCount()) == 40;
  }));
  s.backend().Release();
  std::map<Code, int> codes;
  for (auto& c : calls) {
    ASSERT_TRUE(c->Wait());
    codes[c->status.error_code()]++;
    EXPECT_EQ(c->answers.load(), 1) << "exactly one answer";
    if (c->status.error_code() == Code::RESOURCE_EXHAUSTED) {
      EXPECT_THAT(c->status.error_message(), HasSubstr("queue is full"));
    }
  }
  EXPECT_GT(codes[Code::RESOURCE_EXHAUSTED], 0);
  EXPECT_GT(codes[Code::OK], 0);
  EXPECT_EQ(codes[Code::OK] + codes[Code::RESOURCE_EXHAUSTED], 40);
  grpc::ClientContext ctx;
  v1::GroundResponse resp;
  EXPECT_TRUE(s.stub().Ground(&ctx, RawRequest(), &resp).ok()) << "still serving";
  const std::string scrape = s.Scrape();
  EXPECT_EQ(
      MetricValue(scrape, "potamoi_requests_total{code=\"RESOURCE_EXHAUSTED\",method=\"Ground\"}"),
      codes[Code::RESOURCE_EXHAUSTED]);
}

TEST(ServerE2E, DeadlineHonouredWhileQueued) {
  InProcessServer s;
  s.backend().Hold();
  AsyncGround blocker;
  blocker.request = RawRequest();
  blocker.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(150));
  v1::GroundResponse resp;
  grpc::Status status = s.stub().Ground(&ctx, RawRequest(), &resp);
  EXPECT_EQ(status.error_code(), Code::DEADLINE_EXCEEDED);
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"DEADLINE_EXCEEDED\",method=\"Ground\"}") == 1;
  })) << "the server answered DEADLINE_EXCEEDED and the request left the queue";
  EXPECT_EQ(s.pipeline().InFlightCount(), 1u);
  s.backend().Release();
  ASSERT_TRUE(blocker.Wait());
  EXPECT_TRUE(blocker.status.ok());
  EXPECT_EQ(MetricValue(s.Scrape(), "potamoi_batch_size_count"), 1) << "the expired one never ran";
}

// A client's cancel that reaches the server just before the call's deadline is the
// client's deadline timer firing first: counted as DEADLINE_EXCEEDED, not CANCELLED.
// With 3 s, grpc-timeout's rounding puts the server's deadline ~8 ms after the client's.
TEST(ServerE2E, CancelJustBeforeTheDeadlineCountsAsDeadline) {
  InProcessServer s;
  s.backend().Hold();
  AsyncGround blocker, early, late;
  blocker.request = RawRequest();
  blocker.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);
  early.request = RawRequest();
  early.context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
  early.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 2; }));
  early.context.TryCancel();  // about 3 s before its deadline
  ASSERT_TRUE(early.Wait());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 1; }));
  EXPECT_EQ(MetricValue(s.Scrape(), "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}"),
            1);

  late.request = RawRequest();
  late.context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(3));
  late.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 2; }));
  s.clock().Skip(absl::Milliseconds(2985));  // the server now sees about 25 ms left
  late.context.TryCancel();
  ASSERT_TRUE(late.Wait());
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"DEADLINE_EXCEEDED\",method=\"Ground\"}") == 1;
  }));
  EXPECT_EQ(MetricValue(s.Scrape(), "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}"),
            1);
  s.backend().Release();
  ASSERT_TRUE(blocker.Wait());
}

// A request already running when its client cancels still finishes on the server, but
// the client got CANCELLED, and that is what the metric counts.
TEST(ServerE2E, CancelWhileRunningCountsAsCancelled) {
  InProcessServer s;
  s.backend().Hold();
  AsyncGround running, next;
  running.request = RawRequest();
  running.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);
  running.context.TryCancel();
  ASSERT_TRUE(running.Wait());
  EXPECT_EQ(running.status.error_code(), Code::CANCELLED);
  // Same connection: the next call's headers follow the cancel, so once it is queued the
  // server has seen the cancel.
  next.request = RawRequest();
  next.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 2; }));
  s.backend().Release();
  ASSERT_TRUE(next.Wait());
  EXPECT_TRUE(next.status.ok()) << next.status.error_message();
  EXPECT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}") == 1;
  }));
  EXPECT_EQ(MetricValue(s.Scrape(), "potamoi_requests_total{code=\"OK\",method=\"Ground\"}"), 1);
}

// With the only instance busy on a batch measured at ~1.5 s, a call with 600 ms left is
// refused at once; the same call on the idle server runs (an idle server never sheds).
TEST(ServerE2E, ShedsRequestThatCannotMeetItsDeadline) {
  HarnessOptions o;
  o.backend.batch_ms = 1500;
  InProcessServer s(o);
  {
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    ASSERT_TRUE(s.stub().Ground(&ctx, RawRequest(), &resp).ok());  // measures ~1.5 s
  }
  AsyncGround busy;
  busy.request = RawRequest();
  busy.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.backend().batches_started() == 2; }));
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(600));
    v1::GroundResponse resp;
    const absl::Time start = absl::Now();
    grpc::Status status = s.stub().Ground(&ctx, RawRequest(), &resp);
    EXPECT_EQ(status.error_code(), Code::DEADLINE_EXCEEDED);
    EXPECT_THAT(status.error_message(), HasSubstr("cannot finish before its deadline"));
    EXPECT_THAT(status.error_message(), HasSubstr("1 of 1 instance(s) busy"));
    EXPECT_LT(absl::Now() - start, absl::Milliseconds(500)) << "shed at once, not at the deadline";
  }
  ASSERT_TRUE(busy.Wait());
  EXPECT_TRUE(busy.status.ok()) << busy.status.error_message();
  EXPECT_EQ(MetricValue(s.Scrape(), "potamoi_batch_size_count"), 2) << "the shed call never ran";
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(600));
  v1::GroundResponse resp;
  EXPECT_EQ(s.stub().Ground(&ctx, RawRequest(), &resp).error_code(), Code::DEADLINE_EXCEEDED);
  EXPECT_TRUE(WaitFor([&] { return s.backend().batches_started() == 3; })) << "it ran";
}

TEST(ServerE2E, CancelledRequestLeavesTheQueue) {
  InProcessServer s;
  s.backend().Hold();
  AsyncGround blocker, cancelled;
  blocker.request = RawRequest();
  blocker.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);
  cancelled.request = RawRequest();
  cancelled.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 2; }));
  cancelled.context.TryCancel();
  ASSERT_TRUE(cancelled.Wait());
  EXPECT_EQ(cancelled.status.error_code(), Code::CANCELLED);
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 1; }));
  s.backend().Release();
  ASSERT_TRUE(blocker.Wait());
  const std::string scrape = s.Scrape();
  EXPECT_EQ(MetricValue(scrape, "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}"), 1);
  EXPECT_EQ(MetricValue(scrape, "potamoi_batch_size_count"), 1);
}

// --- streams

class StreamClient {
 public:
  explicit StreamClient(v1::Grounding::Stub& stub) : rw_(stub.GroundStream(&ctx_)) {}
  StreamClient(v1::Grounding::Stub& stub, std::chrono::system_clock::time_point deadline)
      : rw_((ctx_.set_deadline(deadline), stub.GroundStream(&ctx_))) {}
  void Cancel() { ctx_.TryCancel(); }
  bool Config(v1::DropPolicy policy, uint32_t max_queued = 0, const std::string& prompt = "boat") {
    v1::StreamRequest r;
    r.mutable_config()->set_prompt(prompt);
    r.mutable_config()->set_drop_policy(policy);
    r.mutable_config()->set_max_queued_frames(max_queued);
    return rw_->Write(r);
  }
  bool Send(const v1::Frame& f) {
    v1::StreamRequest r;
    *r.mutable_frame() = f;
    return rw_->Write(r);
  }
  bool Write(const v1::StreamRequest& r) { return rw_->Write(r); }
  bool Read(v1::StreamResponse* r) { return rw_->Read(r); }
  std::vector<v1::StreamResponse> CloseAndReadAll() {
    rw_->WritesDone();
    std::vector<v1::StreamResponse> out;
    v1::StreamResponse r;
    while (rw_->Read(&r)) out.push_back(r);
    status_ = rw_->Finish();
    return out;
  }
  const grpc::Status& status() const { return status_; }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>> rw_;
  grpc::Status status_;
};

TEST(ServerE2E, StreamAnswersEveryFrameInOrder) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 64));
  for (uint64_t seq = 1; seq <= 30; ++seq) ASSERT_TRUE(c.Send(RawFrame(seq * 10)));
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 30u);
  for (size_t i = 0; i < answers.size(); ++i) {
    EXPECT_EQ(answers[i].sequence(), (i + 1) * 10) << "answer " << i;
    EXPECT_EQ(answers[i].capture_time_us(), RawFrame((i + 1) * 10).capture_time_us()) << i;
    EXPECT_EQ(answers[i].status_code(), 0) << i;
    EXPECT_FALSE(answers[i].dropped()) << i;
    EXPECT_EQ(answers[i].result().targets_size(), 1) << i;
  }
}

TEST(ServerE2E, StreamLatestOnlyDropsStaleFramesAndSaysWhich) {
  // One preprocessing worker queues the frames in order; with more, frame 4 may be queued
  // before frame 3 and replace both 2 and 3.
  HarnessOptions o;
  o.config.prep_threads = 1;
  InProcessServer s(o);
  s.backend().Hold();
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_LATEST_ONLY));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  s.backend().AwaitBatchesStarted(1);  // frame 1 runs
  // Each frame taken by the worker before the next is sent: one still unprepared when two
  // newer ones arrive is superseded on arrival (StreamLatestOnlyKeepsOneUnpreparedFallback).
  for (int seq : {2, 3, 4}) {
    ASSERT_TRUE(c.Send(RawFrame(seq)));
    ASSERT_TRUE(WaitFor([&] { return s.backend().prepares_started() == seq; }));
  }
  ASSERT_TRUE(WaitFor([&] { return s.metrics().stream_frames_dropped_superseded().Value() == 2; }));
  s.backend().Release();
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 4u);
  EXPECT_EQ(answers[0].sequence(), 1u);
  EXPECT_FALSE(answers[0].dropped());
  EXPECT_EQ(answers[1].sequence(), 2u);
  EXPECT_TRUE(answers[1].dropped());
  EXPECT_EQ(answers[1].superseded_by(), 3u);
  EXPECT_EQ(answers[2].sequence(), 3u);
  EXPECT_TRUE(answers[2].dropped());
  EXPECT_EQ(answers[2].superseded_by(), 4u);
  EXPECT_EQ(answers[3].sequence(), 4u);
  EXPECT_FALSE(answers[3].dropped());
  EXPECT_EQ(answers[3].status_code(), 0);
  // Only the two frames that ran are latencies.
  EXPECT_EQ(
      MetricValue(s.Scrape(), "potamoi_request_duration_seconds_count{method=\"GroundStream\"}"),
      2);
}

TEST(ServerE2E, StreamQueuePolicyBoundsWaitingFrames) {
  InProcessServer s;
  s.backend().Hold();
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 2));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  s.backend().AwaitBatchesStarted(1);
  for (uint64_t seq : {2, 3, 4}) ASSERT_TRUE(c.Send(RawFrame(seq)));
  ASSERT_TRUE(WaitFor([&] { return s.metrics().stream_frames_dropped_queue_full().Value() == 1; }));
  s.backend().Release();
  auto answers = c.CloseAndReadAll();
  ASSERT_EQ(answers.size(), 4u);
  EXPECT_EQ(answers[0].status_code(), 0);
  EXPECT_EQ(answers[1].status_code(), 0);
  EXPECT_EQ(answers[2].status_code(), 0);
  EXPECT_EQ(answers[3].status_code(), static_cast<int>(Code::RESOURCE_EXHAUSTED));
  EXPECT_EQ(answers[3].sequence(), 4u);
  EXPECT_THAT(answers[3].status_message(), HasSubstr("stream queue is full"));
}

TEST(ServerE2E, StreamBadFrameGetsItsOwnErrorAndStreamGoesOn) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 16));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  v1::Frame corrupt = RawFrame(2);
  corrupt.mutable_image()->set_encoded("garbage");
  ASSERT_TRUE(c.Send(corrupt));
  ASSERT_TRUE(c.Send(RawFrame(3)));
  ASSERT_TRUE(c.Send(RawFrame(3)));  // not increasing
  v1::Frame new_prompt = RawFrame(4);
  new_prompt.set_prompt("the kayak");
  ASSERT_TRUE(c.Send(new_prompt));
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok());
  ASSERT_EQ(answers.size(), 5u);
  EXPECT_EQ(answers[0].status_code(), 0);
  EXPECT_EQ(answers[1].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[1].status_message(), HasSubstr("not a PNG or JPEG"));
  EXPECT_EQ(answers[2].status_code(), 0);
  EXPECT_EQ(answers[3].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[3].status_message(), HasSubstr("must increase"));
  EXPECT_EQ(answers[4].status_code(), 0);
  EXPECT_EQ(answers[4].sequence(), 4u);
}

// A newer frame replaces the waiting one only once it is queued to run: a corrupt one (a
// bad signature, a header declaring more pixels than allowed, found on arrival; or a body
// that fails decoding, found later by the preprocessing worker) is answered on its own and
// the waiting frame still runs.
void StreamKeepsTheWaitingFrame(const std::string& corrupt_image, const std::string& message) {
  InProcessServer s;
  s.backend().Hold();
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_LATEST_ONLY));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  s.backend().AwaitBatchesStarted(1);
  ASSERT_TRUE(c.Send(RawFrame(2)));
  v1::Frame corrupt = RawFrame(3);
  corrupt.mutable_image()->set_encoded(corrupt_image);
  ASSERT_TRUE(c.Send(corrupt));
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(), "potamoi_stream_frames_total{code=\"INVALID_ARGUMENT\"}") == 1;
  }));
  s.backend().Release();
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 3u);
  EXPECT_EQ(answers[1].sequence(), 2u);
  EXPECT_EQ(answers[1].status_code(), 0);
  EXPECT_FALSE(answers[1].dropped());
  EXPECT_EQ(answers[2].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[2].status_message(), HasSubstr(message));
}

TEST(ServerE2E, StreamLatestOnlyKeepsTheWaitingFrameWhenTheNewerOneIsCorrupt) {
  struct Corrupt {
    std::string encoded, message;
  };
  for (const Corrupt& bad : {Corrupt{"garbage", "not a PNG or JPEG"},
                             Corrupt{PngHeader(10'000, 10'000), "exceeds the limit"},
                             Corrupt{PngHeader(20'000, 10), "has a side longer than"},
                             Corrupt{PngHeader(8, 8), "decoding failed"}}) {
    SCOPED_TRACE(bad.message);
    StreamKeepsTheWaitingFrame(bad.encoded, bad.message);
  }
}

// A frame refused as it is submitted (the preprocessing queue is full) is answered inside
// Submit; the stream answers it once, in order, and goes on. (Before the fix the slot was
// freed while Submit was still returning: the ASan build reported a use-after-free here.)
TEST(ServerE2E, StreamFrameRefusedAtSubmitIsAnsweredAndStreamGoesOn) {
  HarnessOptions o;
  o.config.prep_threads = 1;
  o.config.prep_queue_size = 1;
  o.backend.prep_ms = 1000;  // the frame must reach Submit while the pool is full
  InProcessServer s(o);
  AsyncGround preparing, queued;
  preparing.request = RawRequest();
  preparing.Start(s.stub());
  ASSERT_TRUE(WaitFor(
      [&] { return s.pipeline().InFlightCount() == 1 && s.pipeline().PrepareQueueDepth() == 0; }));
  queued.request = RawRequest();
  queued.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().PrepareQueueDepth() == 1; }));
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 4));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  v1::StreamResponse first;
  ASSERT_TRUE(c.Read(&first));
  EXPECT_EQ(first.sequence(), 1u);
  EXPECT_EQ(first.status_code(), static_cast<int>(Code::RESOURCE_EXHAUSTED));
  EXPECT_THAT(first.status_message(), HasSubstr("preprocessing queue is full"));
  ASSERT_TRUE(preparing.Wait());
  ASSERT_TRUE(queued.Wait());
  ASSERT_TRUE(c.Send(RawFrame(2)));
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 1u);
  EXPECT_EQ(answers[0].sequence(), 2u);
  EXPECT_EQ(answers[0].status_code(), 0);
}

// Under LATEST_ONLY a newer frame the pipeline refuses on arrival (its preprocessing queue
// full) leaves the waiting frame in place: superseding first lost both.
TEST(ServerE2E, StreamLatestOnlyKeepsTheWaitingFrameWhenTheNewerOneIsRefused) {
  HarnessOptions o;
  o.config.prep_threads = 1;
  o.config.prep_queue_size = 1;
  o.backend.prep_ms = 300;
  InProcessServer s(o);
  AsyncGround preparing;
  preparing.request = RawRequest();
  preparing.Start(s.stub());
  ASSERT_TRUE(WaitFor(
      [&] { return s.pipeline().InFlightCount() == 1 && s.pipeline().PrepareQueueDepth() == 0; }));
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_LATEST_ONLY));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().PrepareQueueDepth() == 1; }));
  ASSERT_TRUE(c.Send(RawFrame(2)));  // finds the queue full
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 2u);
  EXPECT_EQ(answers[0].sequence(), 1u);
  EXPECT_EQ(answers[0].status_code(), 0) << answers[0].status_message();
  EXPECT_FALSE(answers[0].dropped());
  EXPECT_EQ(answers[1].sequence(), 2u);
  EXPECT_EQ(answers[1].status_code(), static_cast<int>(Code::RESOURCE_EXHAUSTED));
  ASSERT_TRUE(preparing.Wait());
}

// Under LATEST_ONLY, frames arriving faster than they can be prepared do not pile up in
// the shared preprocessing queue: of the frames no worker has taken, only the newest older
// one stays (the fallback), the rest are superseded on arrival and never decoded.
TEST(ServerE2E, StreamLatestOnlyKeepsOneUnpreparedFallback) {
  HarnessOptions o;
  o.config.prep_threads = 1;
  o.backend.prep_ms = 1000;  // frames 2-6 must all arrive while frame 1 is prepared
  InProcessServer s(o);
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_LATEST_ONLY));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  ASSERT_TRUE(WaitFor([&] { return s.backend().prepares_started() == 1; }));
  for (uint64_t seq = 2; seq <= 6; ++seq) ASSERT_TRUE(c.Send(RawFrame(seq)));
  ASSERT_TRUE(WaitFor([&] { return s.metrics().stream_frames_dropped_superseded().Value() >= 3; }));
  EXPECT_LE(s.pipeline().PrepareQueueDepth(), 2u) << "the fallback and the newest frame";
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 6u);
  EXPECT_EQ(answers[0].status_code(), 0) << answers[0].status_message();
  for (uint64_t seq = 2; seq <= 4; ++seq) {
    const v1::StreamResponse& a = answers[seq - 1];
    EXPECT_EQ(a.sequence(), seq);
    EXPECT_TRUE(a.dropped()) << seq;
    EXPECT_EQ(a.superseded_by(), seq + 2) << "superseded as frame " << seq + 2 << " arrived";
  }
  EXPECT_EQ(answers[5].sequence(), 6u);
  EXPECT_EQ(answers[5].status_code(), 0) << answers[5].status_message();
  EXPECT_EQ(s.backend().prepares_started(), 3) << "frames 1, 5 (the fallback) and 6 only";
}

// A cancelled stream's frames that were never written are not counted as answered.
TEST(ServerE2E, StreamFramesLeftUnsentAtCancelAreNotCounted) {
  InProcessServer s;
  s.backend().Hold();
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8));
  for (uint64_t seq = 1; seq <= 4; ++seq) ASSERT_TRUE(c.Send(RawFrame(seq)));
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 4; }));
  c.Cancel();
  c.CloseAndReadAll();
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"CANCELLED\",method=\"GroundStream\"}") == 1;
  }));
  s.backend().Release();
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 0; }));
  const std::string scrape = s.Scrape();
  EXPECT_LE(MetricValue(scrape, "potamoi_stream_frames_total{code=\"CANCELLED\"}"), 0) << scrape;
  EXPECT_LE(MetricValue(scrape, "potamoi_stream_frames_total{code=\"OK\"}"), 0) << scrape;
}

// As for Ground: a stream whose client gives up at its deadline counts as
// DEADLINE_EXCEEDED, not CANCELLED.
TEST(ServerE2E, StreamCancelledAtItsDeadlineCountsAsDeadline) {
  InProcessServer s;
  s.backend().Hold();
  StreamClient c(s.stub(), std::chrono::system_clock::now() + std::chrono::seconds(3));
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 4));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  s.backend().AwaitBatchesStarted(1);
  s.clock().Skip(absl::Milliseconds(2985));  // the server now sees about 25 ms left
  c.Cancel();
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"DEADLINE_EXCEEDED\","
                       "method=\"GroundStream\"}") == 1;
  }));
  EXPECT_LE(  // -1: no such series
      MetricValue(s.Scrape(), "potamoi_requests_total{code=\"CANCELLED\",method=\"GroundStream\"}"),
      0);
  s.backend().Release();
  c.CloseAndReadAll();
}

// A vessel that is done cancels its stream with every frame answered: the reads end
// before gRPC reports the cancel, and the stream still counts as CANCELLED, not OK.
TEST(ServerE2E, StreamCancelledWhileIdleCountsAsCancelled) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 4));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  v1::StreamResponse answer;
  ASSERT_TRUE(c.Read(&answer));
  ASSERT_EQ(answer.status_code(), 0);
  c.Cancel();
  c.CloseAndReadAll();
  EXPECT_EQ(c.status().error_code(), Code::CANCELLED);
  ASSERT_TRUE(WaitFor([&] {
    return MetricValue(s.Scrape(),
                       "potamoi_requests_total{code=\"CANCELLED\",method=\"GroundStream\"}") == 1;
  }));
  EXPECT_LE(MetricValue(s.Scrape(), "potamoi_requests_total{code=\"OK\",method=\"GroundStream\"}"),
            0);
}

// The drain stops a stream's reads: the frame already queued is answered, at most the one
// read already under way is refused, and what the client sends later is never read, so a
// vessel that keeps sending cannot hold the call open.
TEST(ServerE2E, StreamStopsReadingWhenTheDrainBegins) {
  InProcessServer s;
  s.backend().Hold();
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 1; }));
  s.service().BeginShutdown(absl::Seconds(10));
  for (uint64_t seq = 2; seq <= 6; ++seq) c.Send(RawFrame(seq));  // may fail once finished
  s.backend().Release();
  auto answers = c.CloseAndReadAll();
  ASSERT_GE(answers.size(), 1u);
  ASSERT_LE(answers.size(), 2u) << "frames sent after the drain began were read";
  EXPECT_EQ(answers[0].sequence(), 1u);
  EXPECT_EQ(answers[0].status_code(), 0) << answers[0].status_message();
  if (answers.size() == 2) {
    EXPECT_EQ(answers[1].sequence(), 2u);
    EXPECT_EQ(answers[1].status_code(), static_cast<int>(Code::UNAVAILABLE));
  }
  EXPECT_EQ(c.status().error_code(), Code::UNAVAILABLE);
  EXPECT_THAT(c.status().error_message(), HasSubstr("shutting down"));
}

TEST(ServerE2E, IdleStreamEndsUnavailableWhenTheDrainBegins) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_LATEST_ONLY));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  v1::StreamResponse answer;
  ASSERT_TRUE(c.Read(&answer));
  s.service().BeginShutdown(absl::Seconds(10));
  EXPECT_FALSE(c.Read(&answer)) << "no answer without a frame";
  EXPECT_TRUE(c.CloseAndReadAll().empty());
  EXPECT_EQ(c.status().error_code(), Code::UNAVAILABLE);
  EXPECT_THAT(c.status().error_message(), HasSubstr("shutting down"));
  StreamClient late(s.stub());
  late.Config(v1::DROP_POLICY_QUEUE);
  EXPECT_TRUE(late.CloseAndReadAll().empty());
  EXPECT_EQ(late.status().error_code(), Code::UNAVAILABLE) << "no new streams while draining";
}

TEST(ServerE2E, StreamMustStartWithConfig) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Send(RawFrame(1)));
  auto answers = c.CloseAndReadAll();
  EXPECT_TRUE(answers.empty());
  EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(c.status().error_message(), HasSubstr("first message must carry `config`"));
}

TEST(ServerE2E, StreamClosedWithoutAnyMessageIsInvalid) {
  InProcessServer s;
  StreamClient c(s.stub());
  EXPECT_TRUE(c.CloseAndReadAll().empty());
  EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(c.status().error_message(), HasSubstr("ended before its first message"));
}

// A frame's invalid prompt fails that frame only: the stream's prompt stays in force.
TEST(ServerE2E, StreamFrameWithAnInvalidPromptKeepsTheStreamsPrompt) {
  HarnessOptions o;
  o.config.max_prompt_chars = 16;
  InProcessServer s(o);
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8, "the boat"));
  v1::Frame blank = RawFrame(1);
  blank.set_prompt(" \t\xe3\x80\x80\x0b ");  // U+3000 and a vertical tab are blank too
  v1::Frame long_prompt = RawFrame(2);
  long_prompt.set_prompt("the red boat approaching us");
  // Left by the normalisation, but nothing the model's tokenizer reads (the backend's
  // check): it became the stream's prompt and failed every frame after it.
  v1::Frame unreadable = RawFrame(3);
  unreadable.set_prompt("\x01\x7f");
  ASSERT_TRUE(c.Send(blank));
  ASSERT_TRUE(c.Send(long_prompt));
  ASSERT_TRUE(c.Send(unreadable));
  ASSERT_TRUE(c.Send(RawFrame(4)));  // no prompt: the stream's
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 4u);
  EXPECT_EQ(answers[0].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[0].status_message(), HasSubstr("frame.prompt: must contain some text"));
  EXPECT_EQ(answers[1].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[1].status_message(), HasSubstr("frame.prompt: 27 characters exceeds"));
  EXPECT_EQ(answers[2].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[2].status_message(), HasSubstr("frame.prompt: nothing left to read"));
  EXPECT_EQ(answers[3].status_code(), 0) << answers[3].status_message();
}

// Without a prompt in the config or the frame, the frame's answer names where to put one.
TEST(ServerE2E, StreamFrameWithoutAnyPromptNamesBothPlaces) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8, ""));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 1u);
  EXPECT_EQ(answers[0].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[0].status_message(),
              HasSubstr("config.prompt (or frame.prompt): must contain some text"));
}

// A stream's calibration is in its config: the message says where to put it.
TEST(ServerE2E, StreamFrameWithRadarButNoCalibrationNamesTheConfig) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8));
  v1::Frame frame = RawFrame(1);
  for (int i = 0; i < 5; ++i) frame.mutable_radar()->add_packed(1);
  ASSERT_TRUE(c.Send(frame));
  auto answers = c.CloseAndReadAll();
  ASSERT_TRUE(c.status().ok()) << c.status().error_message();
  ASSERT_EQ(answers.size(), 1u);
  EXPECT_EQ(answers[0].status_code(), static_cast<int>(Code::INVALID_ARGUMENT));
  EXPECT_THAT(answers[0].status_message(),
              HasSubstr("config.calibration: required when radar points are given "
                        "(intrinsics: 9 or 12 values"));
}

TEST(ServerE2E, StreamConfigWithABlankPromptIsRefused) {
  InProcessServer s;
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8, " \xe3\x80\x80\x0c"));
  c.Send(RawFrame(1));  // may fail: the server may have ended the call already
  auto answers = c.CloseAndReadAll();
  EXPECT_TRUE(answers.empty());
  EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(c.status().error_message(), HasSubstr("config.prompt: must contain some text"));
}

TEST(ServerE2E, StreamConfigWithAMalformedStreamIdIsRefused) {
  InProcessServer s;
  StreamClient c(s.stub());
  v1::StreamRequest config;
  config.mutable_config()->set_prompt("boat");
  config.mutable_config()->set_stream_id("vessel 7\n");
  ASSERT_TRUE(c.Write(config));
  EXPECT_TRUE(c.CloseAndReadAll().empty());
  EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(c.status().error_message(), HasSubstr("config.stream_id: only printable ASCII"));
}

// A calibration the engine would refuse at every frame is refused once, in the config.
TEST(ServerE2E, StreamConfigWithASingularCalibrationIsRefused) {
  InProcessServer s;
  grpc::ClientContext ctx;
  auto rw = s.stub().GroundStream(&ctx);
  v1::StreamRequest config;
  config.mutable_config()->set_prompt("boat");
  v1::Calibration* calibration = config.mutable_config()->mutable_calibration();
  for (int i = 0; i < 9; ++i) calibration->add_intrinsics(i < 3 ? 1 : 0);  // rows 2-3 zero
  for (int i = 0; i < 16; ++i) calibration->add_radar_to_camera(i % 5 == 0);
  rw->Write(config);
  rw->WritesDone();
  v1::StreamResponse answer;
  EXPECT_FALSE(rw->Read(&answer));
  const grpc::Status status = rw->Finish();
  EXPECT_EQ(status.error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(),
              HasSubstr("config.calibration.intrinsics: K (3x3) is singular"));
}

// A second config, an empty message or one that does not parse ends the stream with
// INVALID_ARGUMENT, but only after the frames it had accepted are answered (every frame
// gets one answer).
TEST(ServerE2E, StreamProtocolErrorAnswersTheAcceptedFramesFirst) {
  struct Case {
    const char* name;
    v1::StreamRequest message;
    const char* error;
  };
  std::vector<Case> cases(3);
  cases[0] = {"second config", {}, "`config` is allowed only in the first message"};
  cases[0].message.mutable_config()->set_prompt("the kayak");
  cases[1] = {"empty message", {}, "neither config nor frame"};
  // proto3 strings must be UTF-8: gRPC cannot parse this, and used to report it to the
  // reactor as a half-close (the frame unanswered, the stream OK).
  cases[2] = {"prompt not UTF-8", {}, "does not parse as a StreamRequest"};
  *cases[2].message.mutable_frame() = RawFrame(3);
  cases[2].message.mutable_frame()->set_prompt("the \xff boat");
  for (const Case& bad : cases) {
    SCOPED_TRACE(bad.name);
    InProcessServer s;
    s.backend().Hold();
    StreamClient c(s.stub());
    ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 8));
    ASSERT_TRUE(c.Send(RawFrame(1)));
    ASSERT_TRUE(c.Send(RawFrame(2)));
    s.backend().AwaitBatchesStarted(1);
    ASSERT_TRUE(c.Write(bad.message));
    // Give the server time to read the bad message while both frames are unanswered.
    absl::SleepFor(absl::Milliseconds(100));
    s.backend().Release();
    auto answers = c.CloseAndReadAll();
    ASSERT_EQ(answers.size(), 2u);
    EXPECT_EQ(answers[0].status_code(), 0);
    EXPECT_EQ(answers[1].status_code(), 0);
    EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
    EXPECT_THAT(c.status().error_message(), HasSubstr(bad.error));
  }
}

TEST(ServerE2E, StreamWhoseConfigDoesNotParseIsInvalid) {
  InProcessServer s;
  StreamClient c(s.stub());
  v1::StreamRequest config;
  config.mutable_config()->set_stream_id("usv-\xc3");  // a UTF-8 sequence cut short
  ASSERT_TRUE(c.Write(config));
  EXPECT_TRUE(c.CloseAndReadAll().empty());
  EXPECT_EQ(c.status().error_code(), Code::INVALID_ARGUMENT);
  EXPECT_THAT(c.status().error_message(), HasSubstr("does not parse as a StreamRequest"));
}

TEST(ServerE2E, StreamFramesGoAheadOfQueuedBulkCalls) {
  HarnessOptions o;
  o.config.max_batch_size = 1;
  o.config.max_queue_size = 16;
  o.config.stream_priority_boost_ms = 60'000;  // no aging within this test
  InProcessServer s(o);
  s.backend().Hold();
  AsyncGround blocker;
  blocker.request = RawRequest();
  blocker.Start(s.stub());
  s.backend().AwaitBatchesStarted(1);
  std::vector<std::unique_ptr<AsyncGround>> bulk;
  for (int i = 0; i < 3; ++i) {
    bulk.push_back(std::make_unique<AsyncGround>());
    bulk.back()->request = RawRequest();
    bulk.back()->Start(s.stub());
  }
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().BatchQueueDepth() == 3; }));
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 4));
  ASSERT_TRUE(c.Send(RawFrame(1)));
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().BatchQueueDepth() == 4; }));
  s.backend().Release();
  auto answers = c.CloseAndReadAll();
  ASSERT_EQ(answers.size(), 1u);
  for (auto& b : bulk) ASSERT_TRUE(b->Wait());
  // The frame arrived last but ran right after the blocker: it waited less than every
  // bulk call that was queued before it.
  const double frame_queue_ms = answers[0].result().timings().queue_ms();
  for (auto& b : bulk) EXPECT_LT(frame_queue_ms, b->response.timings().queue_ms());
}

// --- security, health, drain

TEST(ServerE2E, BearerTokenIsRequiredWhenConfigured) {
  HarnessOptions o;
  o.config.auth_token = "s3cret";
  InProcessServer s(o);
  {
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    grpc::Status st = s.stub().Ground(&ctx, RawRequest(), &resp);
    EXPECT_EQ(st.error_code(), Code::UNAUTHENTICATED);
  }
  {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer wrong");
    v1::ModelInfo info;
    EXPECT_EQ(s.stub().GetModelInfo(&ctx, {}, &info).error_code(), Code::UNAUTHENTICATED);
  }
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Bearer s3cret");
  v1::GroundResponse resp;
  EXPECT_TRUE(s.stub().Ground(&ctx, RawRequest(), &resp).ok());
  EXPECT_EQ(HealthStatus(s.NewChannel()), 1) << "health stays open for probes";
}

TEST(ServerE2E, NotServingUntilModelIsReady) {
  HarnessOptions o;
  o.ready = false;
  InProcessServer s(o);
  EXPECT_EQ(HealthStatus(s.NewChannel()), 2);
  grpc::ClientContext ctx;
  v1::GroundResponse resp;
  grpc::Status st = s.stub().Ground(&ctx, RawRequest(), &resp);
  EXPECT_EQ(st.error_code(), Code::FAILED_PRECONDITION);
  EXPECT_THAT(st.error_message(), HasSubstr("model not loaded"));
  s.MakeReady();
  EXPECT_EQ(HealthStatus(s.NewChannel()), 1);
  grpc::ClientContext ctx2;
  EXPECT_TRUE(s.stub().Ground(&ctx2, RawRequest(), &resp).ok());
}

TEST(ServerE2E, ShutdownDrainsInFlightRequests) {
  auto s = std::make_unique<InProcessServer>();
  s->backend().Hold();
  std::vector<std::unique_ptr<AsyncGround>> calls;
  for (int i = 0; i < 5; ++i) {
    calls.push_back(std::make_unique<AsyncGround>());
    calls.back()->request = RawRequest();
    calls.back()->Start(s->stub());
  }
  ASSERT_TRUE(WaitFor([&] { return s->pipeline().InFlightCount() == 5; }));
  StreamClient stream(s->stub());
  ASSERT_TRUE(stream.Config(v1::DROP_POLICY_QUEUE, 8));
  ASSERT_TRUE(stream.Send(RawFrame(1)));
  ASSERT_TRUE(WaitFor([&] { return s->pipeline().InFlightCount() == 6; }));
  std::thread stopper([&] { s->Shutdown(absl::Seconds(10)); });  // releases the backend
  // Read as a vessel's client does, while the server drains: once the drain is over the
  // server closes the connection, and answers still unread in the socket would be lost.
  v1::StreamResponse answer;
  const bool answered = stream.Read(&answer);
  std::vector<bool> finished;
  for (auto& c : calls) finished.push_back(c->Wait());
  stopper.join();
  ASSERT_TRUE(answered) << "the pending frame is answered";
  EXPECT_EQ(answer.status_code(), 0);
  for (size_t i = 0; i < calls.size(); ++i) {
    ASSERT_TRUE(finished[i]);
    EXPECT_TRUE(calls[i]->status.ok())
        << "in-flight work finishes: " << calls[i]->status.error_message();
  }
  EXPECT_TRUE(stream.CloseAndReadAll().empty());
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  v1::GroundResponse resp;
  EXPECT_FALSE(s->stub().Ground(&ctx, RawRequest(), &resp).ok()) << "no longer accepting";
}

// On a one-instance server: `running`'s batch starts and is held, `queued` waits behind it.
void HoldOneRunningOneQueued(InProcessServer& s, AsyncGround& running, AsyncGround& queued) {
  s.backend().Hold();
  running.request = RawRequest();
  running.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.backend().batches_started() == 1; }));
  queued.request = RawRequest();
  queued.Start(s.stub());
  ASSERT_TRUE(WaitFor([&] { return s.pipeline().InFlightCount() == 2; }));
}

// Calls still out when the shutdown grace ends are cut: the client gets gRPC's own
// UNAVAILABLE, and the server counts (and logs) them UNAVAILABLE too, not CANCELLED "by the
// client": the queued one at once, the one whose batch was running when its too-late answer
// comes.
TEST(ServerE2E, CallsQueuedPastTheShutdownGraceAreUnavailable) {
  HarnessOptions o;
  o.config.instances = 1;
  auto s = std::make_unique<InProcessServer>(o);
  AsyncGround running, queued;
  ASSERT_NO_FATAL_FAILURE(HoldOneRunningOneQueued(*s, running, queued));
  std::thread stopper([&] { s->Shutdown(absl::Milliseconds(100), /*release_backend=*/false); });
  ASSERT_TRUE(queued.Wait());
  s->backend().Release();
  ASSERT_TRUE(running.Wait());
  stopper.join();
  EXPECT_EQ(queued.status.error_code(), Code::UNAVAILABLE) << queued.status.error_message();
  EXPECT_FALSE(running.status.ok()) << "its answer came after the call was cut";
  // The exposer outlives the gRPC server.
  const std::string unavailable = "potamoi_requests_total{code=\"UNAVAILABLE\",method=\"Ground\"}";
  EXPECT_TRUE(WaitFor([&] { return MetricValue(s->Scrape(), unavailable) == 2; })) << s->Scrape();
  EXPECT_LE(
      MetricValue(s->Scrape(), "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}"), 0);
}

// During the drain a client's cancel is CANCELLED in the metrics (and a deadline
// DEADLINE_EXCEEDED); only the calls gRPC cuts when the grace ends count UNAVAILABLE
// (every cancel during the drain used to).
TEST(ServerE2E, CancelDuringTheDrainCountsAsCancelled) {
  HarnessOptions o;
  o.config.instances = 1;
  auto s = std::make_unique<InProcessServer>(o);
  AsyncGround running, queued;
  ASSERT_NO_FATAL_FAILURE(HoldOneRunningOneQueued(*s, running, queued));
  std::thread stopper([&] { s->Shutdown(absl::Seconds(20), /*release_backend=*/false); });
  ASSERT_TRUE(WaitFor([&] { return s->service().shutting_down(); }));
  queued.context.TryCancel();
  ASSERT_TRUE(queued.Wait());
  s->backend().Release();
  ASSERT_TRUE(running.Wait());
  stopper.join();
  EXPECT_EQ(queued.status.error_code(), Code::CANCELLED) << queued.status.error_message();
  EXPECT_TRUE(running.status.ok()) << running.status.error_message();
  const std::string cancelled = "potamoi_requests_total{code=\"CANCELLED\",method=\"Ground\"}";
  EXPECT_TRUE(WaitFor([&] { return MetricValue(s->Scrape(), cancelled) == 1; })) << s->Scrape();
  EXPECT_LE(
      MetricValue(s->Scrape(), "potamoi_requests_total{code=\"UNAVAILABLE\",method=\"Ground\"}"),
      0);
}

// "No deadline" spelt as a deadline centuries away (Python's timeout=1e10, Java's
// withDeadlineAfter(Long.MAX_VALUE)) is served: a review feared that the server's
// nanosecond clock wraps past 2262 and refuses the call; it does not (checked here).
TEST(ServerE2E, ADeadlineCenturiesAwayIsNoDeadline) {
  InProcessServer s;
  grpc::ClientContext ctx;
  ctx.set_deadline(gpr_time_add(gpr_now(GPR_CLOCK_REALTIME),
                                gpr_time_from_seconds(int64_t{300} * 365 * 86400, GPR_TIMESPAN)));
  v1::GroundResponse resp;
  const grpc::Status st = s.stub().Ground(&ctx, RawRequest(), &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
}

TEST(ServerE2E, MetricsAgreeWithRequestsSent) {
  InProcessServer s;
  constexpr int kOk = 7, kBad = 3, kFrames = 5;
  for (int i = 0; i < kOk; ++i) {
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    ASSERT_TRUE(s.stub().Ground(&ctx, RawRequest(), &resp).ok());
  }
  for (int i = 0; i < kBad; ++i) {
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    v1::GroundRequest req = RawRequest();
    req.clear_prompt();
    ASSERT_EQ(s.stub().Ground(&ctx, req, &resp).error_code(), Code::INVALID_ARGUMENT);
  }
  StreamClient c(s.stub());
  ASSERT_TRUE(c.Config(v1::DROP_POLICY_QUEUE, 16));
  for (int i = 1; i <= kFrames; ++i) ASSERT_TRUE(c.Send(RawFrame(i)));
  ASSERT_EQ(c.CloseAndReadAll().size(), static_cast<size_t>(kFrames));
  grpc::ClientContext ctx;
  v1::ModelInfo info;
  ASSERT_TRUE(s.stub().GetModelInfo(&ctx, {}, &info).ok());

  ASSERT_TRUE(WaitFor([&] {  // a stream is counted in OnDone, just after the client sees it end
    return MetricValue(s.Scrape(), "potamoi_requests_in_flight{method=\"GroundStream\"}") == 0;
  }));
  const std::string m = s.Scrape();
  EXPECT_EQ(MetricValue(m, "potamoi_requests_total{code=\"OK\",method=\"Ground\"}"), kOk);
  EXPECT_EQ(MetricValue(m, "potamoi_requests_total{code=\"INVALID_ARGUMENT\",method=\"Ground\"}"),
            kBad);
  EXPECT_EQ(MetricValue(m, "potamoi_requests_total{code=\"OK\",method=\"GroundStream\"}"), 1);
  EXPECT_EQ(MetricValue(m, "potamoi_requests_total{code=\"OK\",method=\"GetModelInfo\"}"), 1);
  EXPECT_EQ(MetricValue(m, "potamoi_stream_frames_total{code=\"OK\"}"), kFrames);
  EXPECT_EQ(MetricValue(m, "potamoi_request_duration_seconds_count{method=\"Ground\"}"),
            kOk + kBad);
  EXPECT_EQ(MetricValue(m, "potamoi_batch_size_sum"), kOk + kFrames);
  EXPECT_EQ(MetricValue(m, "potamoi_queue_duration_seconds_count"), kOk + kFrames);
  EXPECT_EQ(MetricValue(m, "potamoi_preprocess_duration_seconds_count"), kOk + kFrames);
  EXPECT_EQ(MetricValue(m, "potamoi_inference_energy_joules_count"), kOk + kFrames);
  EXPECT_EQ(MetricValue(m, "potamoi_requests_in_flight{method=\"Ground\"}"), 0);
  EXPECT_EQ(MetricValue(m, "potamoi_prompt_cache_misses_total"), 2) << "two distinct prompts";
  EXPECT_EQ(MetricValue(m, "potamoi_prompt_cache_hits_total"), kOk + kFrames - 2);
  EXPECT_GT(MetricValue(m, "potamoi_process_resident_memory_bytes"), -1);
}

}  // namespace
}  // namespace potamoi::testing
