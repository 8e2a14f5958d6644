// InferencePipeline on the fake backend, without gRPC: every job gets exactly one answer,
// with the status its fate calls for (pipeline.h), also when Stop() races with Submit.
#include "server/service/pipeline.h"

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/testing/fake_backend.h"
#include "tests/server/wait_for.h"

namespace potamoi::server {
namespace {

using ::potamoi::testing::WaitFor;
using ::testing::HasSubstr;

// Every answer of every job, by the index the test gave the job.
class Answers {
 public:
  std::function<void(absl::StatusOr<JobResult>)> For(int job) {
    return [this, job](absl::StatusOr<JobResult> r) {
      absl::MutexLock lock(&mu_);
      by_job_[job].push_back(r.status());
      if (r.ok()) results_.emplace(job, *std::move(r));
    };
  }
  int count() const {
    absl::MutexLock lock(&mu_);
    int n = 0;
    for (const auto& [job, statuses] : by_job_) n += static_cast<int>(statuses.size());
    return n;
  }
  // The job's only answer; a test failure if it has none or several.
  absl::Status Of(int job) const {
    absl::MutexLock lock(&mu_);
    auto it = by_job_.find(job);
    if (it == by_job_.end() || it->second.size() != 1) {
      ADD_FAILURE() << "job " << job << " has " << (it == by_job_.end() ? 0 : it->second.size())
                    << " answers";
      return absl::UnknownError("not answered exactly once");
    }
    return it->second.front();
  }
  // The job's first successful result, if any.
  std::optional<JobResult> ResultOf(int job) const {
    absl::MutexLock lock(&mu_);
    auto it = results_.find(job);
    if (it == results_.end()) return std::nullopt;
    return it->second;
  }
  void Clear() {
    absl::MutexLock lock(&mu_);
    by_job_.clear();
    results_.clear();
  }
  std::map<int, std::vector<absl::Status>> all() const {
    absl::MutexLock lock(&mu_);
    return by_job_;
  }

 private:
  mutable absl::Mutex mu_;
  std::map<int, std::vector<absl::Status>> by_job_ ABSL_GUARDED_BY(mu_);
  std::map<int, JobResult> results_ ABSL_GUARDED_BY(mu_);
};

class PipelineTest : public ::testing::Test {
 protected:
  void Start(PipelineOptions options, FakeBackendOptions fake = {.batch_ms = 1, .sample_ms = 0}) {
    backend_ = std::make_unique<FakeBackend>(fake);
    auto p = InferencePipeline::Create(backend_.get(), options, &metrics_, nullptr, &clock_);
    ASSERT_TRUE(p.ok()) << p.status();
    pipeline_ = std::move(*p);
  }

  static PipelineOptions OneAtATime() {
    PipelineOptions o;
    o.policy.max_batch_size = 1;
    o.policy.max_queue_delay = absl::ZeroDuration();
    o.prep_threads = 1;
    return o;
  }

  // A job whose prepare is the fake engine's on a small raw frame (4 x 4, or `width` x
  // `height`: the fake answers a box and masks of the frame's size).
  JobSpec Spec(int job, int width = 4, int height = 4) {
    JobSpec spec;
    spec.prepare = [this, width, height] {
      engine::GroundInput in;
      in.image = {.format = engine::PixelFormat::kRgb8,
                  .bytes = std::span<const uint8_t>(pixels_).first(size_t(width) * height * 3),
                  .width = width,
                  .height = height};
      in.prompt = "the boat";
      return backend_->Prepare(in);
    };
    spec.done = answers_.For(job);
    return spec;
  }

  // Spec(job) whose prepare signals `entered`, then waits for `gate`: it holds the only
  // preprocessing worker.
  JobSpec Blocking(int job, absl::Notification* entered, absl::Notification* gate) {
    JobSpec spec = Spec(job);
    spec.prepare = [entered, gate, prepare = spec.prepare] {
      entered->Notify();
      gate->WaitForNotification();
      return prepare();
    };
    return spec;
  }

  // One preprocessing worker, a queue of one, and job 0 holding the worker until `gate`.
  void StartWithTheWorkerHeld(absl::Notification* gate) {
    PipelineOptions o = OneAtATime();
    o.prep_queue_size = 1;
    Start(o);
    absl::Notification entered;
    pipeline_->Submit(Blocking(0, &entered, gate));
    entered.WaitForNotification();
  }

  // Declared before the pipeline, so they outlive the answers its destructor may give.
  const std::vector<uint8_t> pixels_ = std::vector<uint8_t>(16 * 16 * 3, 128);
  Answers answers_;
  batcher::MonotonicClock clock_;
  metrics::Metrics metrics_;
  std::unique_ptr<FakeBackend> backend_;
  std::unique_ptr<InferencePipeline> pipeline_;
};

TEST_F(PipelineTest, AnswersAJobWithTheEnginesResult) {
  Start(OneAtATime());
  pipeline_->Submit(Spec(0));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 1; }));
  EXPECT_TRUE(answers_.Of(0).ok()) << answers_.Of(0);
  const std::optional<JobResult> r = answers_.ResultOf(0);
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->output.targets.size(), 1u);
  EXPECT_FLOAT_EQ(r->output.targets[0].box[2], 3.0f);  // the fake's box: 3/4 of the width
  EXPECT_EQ(r->batch_size, 1);
}

// Each job of a batch gets its own sample's output: identical requests everywhere else in
// the suites could not tell a pipeline that handed job i the answer of job j.
TEST_F(PipelineTest, EachJobOfABatchGetsItsOwnOutput) {
  PipelineOptions o = OneAtATime();
  o.policy.max_batch_size = 4;
  o.policy.max_queue_delay = absl::Seconds(5);  // the batch closes when full, not by time
  Start(o);
  const std::vector<std::pair<int, int>> sizes = {{4, 4}, {16, 8}, {8, 2}, {2, 16}};
  for (int j = 0; j < 4; ++j) pipeline_->Submit(Spec(j, sizes[j].first, sizes[j].second));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 4; }));
  for (int j = 0; j < 4; ++j) {
    const std::optional<JobResult> r = answers_.ResultOf(j);
    ASSERT_TRUE(r.has_value()) << "job " << j << ": " << answers_.Of(j);
    EXPECT_EQ(r->batch_size, 4) << "job " << j;
    ASSERT_EQ(r->output.targets.size(), 1u) << "job " << j;
    EXPECT_FLOAT_EQ(r->output.targets[0].box[2], 0.75f * sizes[j].first) << "job " << j;
    EXPECT_FLOAT_EQ(r->output.targets[0].box[3], 0.75f * sizes[j].second) << "job " << j;
    EXPECT_EQ(r->output.mask.width, sizes[j].first) << "job " << j;
    EXPECT_EQ(r->output.mask.height, sizes[j].second) << "job " << j;
  }
}

TEST_F(PipelineTest, SubmitAfterStopIsUnavailableAndAnsweredAtOnce) {
  Start(OneAtATime());
  pipeline_->Stop();
  pipeline_->Submit(Spec(0));
  // Answered inside Submit: no thread is left to answer it later.
  ASSERT_EQ(answers_.count(), 1);
  EXPECT_EQ(answers_.Of(0).code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(answers_.Of(0).message(), HasSubstr("shutting down"));
}

TEST_F(PipelineTest, StopRejectsQueuedJobsAndLetsTheRunningBatchFinish) {
  Start(OneAtATime());
  backend_->Hold();
  for (int i = 0; i < 3; ++i) pipeline_->Submit(Spec(i));
  backend_->AwaitBatchesStarted(1);
  ASSERT_TRUE(WaitFor([&] { return pipeline_->BatchQueueDepth() == 2; }));
  std::thread stopper([&] { pipeline_->Stop(); });
  // The two queued jobs are refused while the held batch still runs.
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 2; }));
  backend_->Release();
  stopper.join();
  ASSERT_EQ(answers_.count(), 3);
  EXPECT_TRUE(answers_.Of(0).ok()) << answers_.Of(0);
  for (int i : {1, 2}) {
    EXPECT_EQ(answers_.Of(i).code(), absl::StatusCode::kUnavailable) << answers_.Of(i);
  }
}

TEST_F(PipelineTest, FullPreprocessingQueueIsResourceExhausted) {
  absl::Notification gate;
  StartWithTheWorkerHeld(&gate);
  pipeline_->Submit(Spec(1));  // waits in the queue
  pipeline_->Submit(Spec(2));  // finds it full
  ASSERT_EQ(answers_.count(), 1);
  EXPECT_EQ(answers_.Of(2).code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(answers_.Of(2).message(), HasSubstr("preprocessing queue is full"));
  gate.Notify();
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 3; }));
  EXPECT_TRUE(answers_.Of(0).ok());
  EXPECT_TRUE(answers_.Of(1).ok());
}

// A cancelled job waiting for preprocessing is answered at once and frees its place in the
// bounded queue: it used to hold it until a worker reached it.
TEST_F(PipelineTest, CancelTakesAJobOutOfThePreprocessingQueue) {
  absl::Notification gate;
  StartWithTheWorkerHeld(&gate);
  std::shared_ptr<JobControl> waiting = pipeline_->Submit(Spec(1));
  ASSERT_EQ(pipeline_->PrepareQueueDepth(), 1u);
  waiting->Cancel(absl::CancelledError("client went away"));
  ASSERT_EQ(answers_.count(), 1) << "answered by Cancel itself";
  EXPECT_EQ(answers_.Of(1), absl::CancelledError("client went away"));
  EXPECT_EQ(pipeline_->PrepareQueueDepth(), 0u);
  pipeline_->Submit(Spec(2));  // the freed place
  EXPECT_EQ(answers_.count(), 1) << "job 2 was refused: " << answers_.Of(2);
  gate.Notify();
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 3; }));
  EXPECT_TRUE(answers_.Of(0).ok());
  EXPECT_TRUE(answers_.Of(2).ok());
  EXPECT_EQ(pipeline_->InFlightCount(), 0u);
}

// Something thrown that is not a std::exception is an answer too, not a lost job.
// A failed batch's jobs get its status, and their waiting and the batch's time are still
// measured.
TEST_F(PipelineTest, FailedBatchIsEveryJobsAnswerAndStillMeasured) {
  Start(OneAtATime());
  JobSpec failing = Spec(0);
  failing.prepare = [this] {
    engine::GroundInput in;
    in.image = {.format = engine::PixelFormat::kRgb8, .bytes = pixels_, .width = 4, .height = 4};
    in.prompt = kFakeFailingPrompt;
    return backend_->Prepare(in);
  };
  pipeline_->Submit(std::move(failing));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 1; }));
  EXPECT_EQ(answers_.Of(0).code(), absl::StatusCode::kInternal);
  EXPECT_EQ(metrics_.queue_duration().Collect().histogram.sample_count, 1u);
  EXPECT_EQ(metrics_.inference_duration().Collect().histogram.sample_count, 1u);
}

TEST_F(PipelineTest, NonStandardThrowsAreTheJobsAnswer) {
  Start(OneAtATime());
  JobSpec throwing = Spec(0);
  throwing.prepare = []() -> absl::StatusOr<engine::PreparedSample> { throw 42; };
  pipeline_->Submit(std::move(throwing));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 1; }));
  EXPECT_EQ(answers_.Of(0).code(), absl::StatusCode::kInternal);
  EXPECT_THAT(answers_.Of(0).message(), HasSubstr("non-standard exception"));
}

TEST_F(PipelineTest, CallbacksThatThrowDoNotStopTheInstanceThread) {
  Start(OneAtATime());
  JobSpec throws_after_answering = Spec(0);
  throws_after_answering.done = [record = answers_.For(0)](absl::StatusOr<JobResult> r) {
    record(std::move(r));
    throw std::runtime_error("the caller's answer path broke");
  };
  JobSpec throwing_start = Spec(1);
  throwing_start.on_start = [] { throw 7; };
  pipeline_->Submit(std::move(throws_after_answering));
  pipeline_->Submit(std::move(throwing_start));
  pipeline_->Submit(Spec(2));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 3; }));
  EXPECT_TRUE(answers_.Of(0).ok()) << answers_.Of(0);
  EXPECT_TRUE(answers_.Of(1).ok()) << "a throwing on_start still runs the job: " << answers_.Of(1);
  EXPECT_TRUE(answers_.Of(2).ok()) << answers_.Of(2);
}

TEST_F(PipelineTest, PrepareFailuresAreTheJobsAnswer) {
  Start(OneAtATime());
  JobSpec refused = Spec(0);
  refused.prepare = [] { return absl::InvalidArgumentError("image: not a PNG or JPEG file"); };
  JobSpec throwing = Spec(1);
  throwing.prepare = []() -> absl::StatusOr<engine::PreparedSample> {
    throw std::runtime_error("decoder exploded");
  };
  pipeline_->Submit(std::move(refused));
  pipeline_->Submit(std::move(throwing));
  pipeline_->Submit(Spec(2));  // the worker survived the exception
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 3; }));
  EXPECT_EQ(answers_.Of(0), absl::InvalidArgumentError("image: not a PNG or JPEG file"));
  EXPECT_EQ(answers_.Of(1).code(), absl::StatusCode::kInternal);
  EXPECT_THAT(answers_.Of(1).message(), HasSubstr("preprocessing threw: decoder exploded"));
  EXPECT_TRUE(answers_.Of(2).ok()) << answers_.Of(2);
}

// on_enqueued comes before the answer even when the batch runs at once (the answer
// waits for it), and not at all for a job that never reached the batch queue.
TEST_F(PipelineTest, OnEnqueuedRunsBeforeTheAnswerAndOnlyForQueuedJobs) {
  Start(OneAtATime());
  absl::Mutex mu;
  std::vector<std::string> events;
  auto record = [&](std::string e) {
    absl::MutexLock lock(&mu);
    events.push_back(std::move(e));
  };
  JobSpec queued = Spec(0);
  queued.on_enqueued = [&] {
    absl::SleepFor(absl::Milliseconds(100));  // the 1 ms batch has long finished
    record("queued: on_enqueued");
  };
  queued.done = [&, done = queued.done](absl::StatusOr<JobResult> r) {
    record("queued: done");
    done(std::move(r));
  };
  JobSpec refused = Spec(1);
  refused.prepare = [] { return absl::InvalidArgumentError("image: corrupt"); };
  refused.on_enqueued = [&] { record("refused: on_enqueued"); };
  pipeline_->Submit(std::move(queued));
  pipeline_->Submit(std::move(refused));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 2; }));
  EXPECT_TRUE(answers_.Of(0).ok()) << answers_.Of(0);
  EXPECT_EQ(answers_.Of(1).code(), absl::StatusCode::kInvalidArgument);
  absl::MutexLock lock(&mu);
  EXPECT_THAT(events, ::testing::ElementsAre("queued: on_enqueued", "queued: done"));
}

TEST_F(PipelineTest, CancelEndsAQueuedJobButNotARunningOne) {
  Start(OneAtATime());
  backend_->Hold();
  std::shared_ptr<JobControl> running = pipeline_->Submit(Spec(0));
  std::shared_ptr<JobControl> queued = pipeline_->Submit(Spec(1));
  backend_->AwaitBatchesStarted(1);
  ASSERT_TRUE(WaitFor([&] { return pipeline_->BatchQueueDepth() == 1; }));
  queued->Cancel(absl::CancelledError("client went away"));
  running->Cancel(absl::CancelledError("too late"));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 1; }));
  EXPECT_EQ(answers_.Of(1), absl::CancelledError("client went away"));
  backend_->Release();
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 2; }));
  EXPECT_TRUE(answers_.Of(0).ok()) << "a started batch cannot be cancelled: " << answers_.Of(0);
}

// The next batch can be handed to an instance while its thread still answers the last
// one: a job cancelled, or past its deadline, in that gap is answered so without running.
TEST_F(PipelineTest, JobEndedWhileItsBatchWaitedForTheInstanceDoesNotRun) {
  for (const bool by_deadline : {false, true}) {
    SCOPED_TRACE(by_deadline ? "deadline" : "cancel");
    Start(OneAtATime());
    backend_->Hold();
    absl::Notification answering, gate;
    JobSpec first = Spec(0);
    first.done = [&, record = first.done](absl::StatusOr<JobResult> r) {
      answering.Notify();
      gate.WaitForNotification();  // the instance thread, answering job 0
      record(std::move(r));
    };
    pipeline_->Submit(std::move(first));
    backend_->AwaitBatchesStarted(1);
    JobSpec second = Spec(1);
    if (by_deadline) second.deadline = absl::Now() + absl::Milliseconds(300);
    std::shared_ptr<JobControl> queued = pipeline_->Submit(std::move(second));
    ASSERT_TRUE(WaitFor([&] { return pipeline_->BatchQueueDepth() == 1; }));
    backend_->Release();
    answering.WaitForNotification();
    ASSERT_TRUE(WaitFor([&] { return pipeline_->BatchQueueDepth() == 0; }));  // handed over
    if (by_deadline) {
      absl::SleepFor(absl::Milliseconds(400));
    } else {
      queued->Cancel(absl::CancelledError("client went away"));
    }
    gate.Notify();
    ASSERT_TRUE(WaitFor([&] { return answers_.count() == 2; }));
    EXPECT_TRUE(answers_.Of(0).ok());
    if (by_deadline) {
      EXPECT_EQ(answers_.Of(1).code(), absl::StatusCode::kDeadlineExceeded) << answers_.Of(1);
    } else {
      EXPECT_EQ(answers_.Of(1), absl::CancelledError("client went away"));
    }
    EXPECT_EQ(backend_->batches_started(), 1);
    // The instance is free again: a later job runs.
    pipeline_->Submit(Spec(2));
    ASSERT_TRUE(WaitFor([&] { return answers_.count() == 3; }));
    EXPECT_TRUE(answers_.Of(2).ok());
    pipeline_.reset();
    answers_.Clear();
  }
}

TEST_F(PipelineTest, PassedDeadlineIsDeadlineExceeded) {
  Start(OneAtATime());
  JobSpec late = Spec(0);
  late.deadline = absl::Now() - absl::Milliseconds(1);
  pipeline_->Submit(std::move(late));
  ASSERT_TRUE(WaitFor([&] { return answers_.count() == 1; }));
  EXPECT_EQ(answers_.Of(0).code(), absl::StatusCode::kDeadlineExceeded);
}

// Submitters keep going while the pipeline stops, and a little after: whichever step a job
// reached (queued for preprocessing, prepared, in a batch, not yet submitted) it is
// answered once, and what was submitted before Stop() is answered when Stop() returns.
TEST_F(PipelineTest, EveryJobIsAnsweredOnceWhenStopRacesWithSubmit) {
  PipelineOptions o;
  o.policy.max_batch_size = 4;
  o.policy.max_queue_delay = absl::Microseconds(200);
  o.prep_threads = 2;
  o.prep_queue_size = 8;
  Start(o);
  constexpr int kThreads = 3, kMaxJobsEach = 5000, kJobsAfterStop = 20;
  std::atomic<int> submitted{0};
  std::atomic<bool> stopped{false};
  std::vector<std::thread> submitters;
  for (int t = 0; t < kThreads; ++t) {
    submitters.emplace_back([&, t] {
      int after_stop = 0;
      for (int i = 0; i < kMaxJobsEach && after_stop < kJobsAfterStop; ++i) {
        if (stopped.load()) ++after_stop;
        pipeline_->Submit(Spec(t * kMaxJobsEach + i));
        submitted.fetch_add(1);
        absl::SleepFor(absl::Microseconds(50));
      }
    });
  }
  ASSERT_TRUE(WaitFor([&] { return answers_.count() > 0 && submitted.load() >= 100; }));
  const int submitted_before_stop = submitted.load();
  pipeline_->Stop();
  const int answered_at_stop = answers_.count();
  stopped.store(true);
  for (auto& s : submitters) s.join();
  EXPECT_GE(answered_at_stop, submitted_before_stop);
  ASSERT_EQ(answers_.count(), submitted.load()) << "jobs after Stop are answered in Submit";
  int ok = 0, unavailable = 0;
  for (const auto& [job, statuses] : answers_.all()) {
    ASSERT_EQ(statuses.size(), 1u) << "job " << job;
    const absl::StatusCode code = statuses.front().code();
    ok += code == absl::StatusCode::kOk;
    unavailable += code == absl::StatusCode::kUnavailable;
    EXPECT_TRUE(code == absl::StatusCode::kOk || code == absl::StatusCode::kUnavailable ||
                code == absl::StatusCode::kResourceExhausted)
        << "job " << job << ": " << statuses.front();
  }
  EXPECT_GT(ok, 0);
  EXPECT_GE(unavailable, kThreads * kJobsAfterStop) << "every job after Stop is Unavailable";
}

}  // namespace
}  // namespace potamoi::server
