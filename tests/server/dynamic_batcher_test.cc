// DynamicBatcher with a FakeClock and a recording executor, driven by Pump(): every
// test is deterministic and sleeps nowhere. The last test runs the real batcher thread
// under concurrency (for TSan), still without sleeps.
#include "server/batcher/dynamic_batcher.h"

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace potamoi::server::batcher {
namespace {

using ::testing::ElementsAre;

// What happened to each request, by id.
struct Log {
  std::mutex mu;
  std::map<uint64_t, absl::Status> rejected;
};

class TestRequest : public Request {
 public:
  TestRequest(uint64_t id, Priority p, absl::Time deadline, Log* log)
      : Request(id, p, deadline), log_(log) {}
  void Reject(const absl::Status& status) override {
    std::lock_guard<std::mutex> lock(log_->mu);
    log_->rejected[id()] = status;
  }

 private:
  Log* log_;
};

class RecordingExecutor : public Executor {
 public:
  void Execute(Batch batch) override {
    std::lock_guard<std::mutex> lock(mu_);
    batches_.push_back(std::move(batch));
  }
  std::vector<Batch> Take() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::exchange(batches_, {});
  }

 private:
  std::mutex mu_;
  std::vector<Batch> batches_;
};

std::vector<uint64_t> Ids(const Batch& b) {
  std::vector<uint64_t> ids;
  for (const auto& r : b.requests) ids.push_back(r->id());
  return ids;
}

class DynamicBatcherTest : public ::testing::Test {
 protected:
  void Make(BatchPolicy policy) {
    auto b = DynamicBatcher::Create(
        {.policy = policy, .clock = &clock_, .executor = &executor_, .start_thread = false});
    ASSERT_TRUE(b.ok()) << b.status();
    batcher_ = std::move(*b);
  }
  absl::Status Add(uint64_t id, Priority p = Priority::kBulk,
                   absl::Time deadline = absl::InfiniteFuture()) {
    std::unique_ptr<Request> r = std::make_unique<TestRequest>(id, p, deadline, &log_);
    absl::Status s = batcher_->Enqueue(r);
    EXPECT_EQ(s.ok(), r == nullptr) << "ownership must follow the status";
    return s;
  }
  absl::Status Rejection(uint64_t id) {
    std::lock_guard<std::mutex> lock(log_.mu);
    auto it = log_.rejected.find(id);
    return it == log_.rejected.end() ? absl::OkStatus() : it->second;
  }
  // With max batch 1 and one instance: pumps `n` times, each time finishing the single
  // batch that must have formed, and returns the request ids in the order they ran.
  std::vector<uint64_t> DrainOneBatchAtATime(int n) {
    std::vector<uint64_t> order;
    for (int i = 0; i < n; ++i) {
      const int batches = batcher_->Pump().batches;
      if (batches != 1) {
        ADD_FAILURE() << "pass " << i << ": " << batches << " batches, expected 1";
        break;
      }
      Batch b = std::move(executor_.Take().at(0));
      order.push_back(b.requests.at(0)->id());
      batcher_->OnBatchDone(b.instance, absl::Milliseconds(1));
    }
    return order;
  }
  static BatchPolicy Policy(int max_batch, absl::Duration delay, int instances = 1) {
    BatchPolicy p;
    p.max_batch_size = max_batch;
    p.max_queue_delay = delay;
    p.n_instances = instances;
    return p;
  }

  FakeClock clock_{absl::FromUnixSeconds(1000)};
  RecordingExecutor executor_;
  Log log_;
  std::unique_ptr<DynamicBatcher> batcher_;
};

TEST_F(DynamicBatcherTest, CreateRejectsBadPolicy) {
  BatchPolicy p;
  p.max_batch_size = 0;
  auto b = DynamicBatcher::Create(
      {.policy = p, .clock = &clock_, .executor = &executor_, .start_thread = false});
  EXPECT_EQ(b.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(b.status().message()), ::testing::HasSubstr("max_batch_size"));
  BatcherOptions no_clock_options;
  no_clock_options.executor = &executor_;
  auto no_clock = DynamicBatcher::Create(no_clock_options);
  EXPECT_EQ(no_clock.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(DynamicBatcherTest, ClosesFullBatchAtOnce) {
  Make(Policy(4, absl::Milliseconds(10)));
  for (uint64_t id = 1; id <= 5; ++id) ASSERT_TRUE(Add(id).ok());
  EXPECT_EQ(batcher_->Pump().batches, 1);
  auto batches = executor_.Take();
  ASSERT_EQ(batches.size(), 1u);
  EXPECT_EQ(batches[0].reason, CloseReason::kFull);
  EXPECT_THAT(Ids(batches[0]), ElementsAre(1, 2, 3, 4));
  EXPECT_EQ(batcher_->queue_depth(), 1u);
  EXPECT_EQ(batcher_->InFlightCount(), 5u);
}

TEST_F(DynamicBatcherTest, FlushesAtMaxQueueDelay) {
  Make(Policy(8, absl::Milliseconds(2)));
  const absl::Time t0 = clock_.Now();
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2).ok());
  auto pass = batcher_->Pump();
  EXPECT_EQ(pass.batches, 0);
  EXPECT_EQ(pass.next_wakeup, t0 + absl::Milliseconds(2));
  clock_.Advance(absl::Microseconds(1999));
  EXPECT_EQ(batcher_->Pump().batches, 0);
  clock_.Advance(absl::Microseconds(1));
  EXPECT_EQ(batcher_->Pump().batches, 1);
  auto batches = executor_.Take();
  ASSERT_EQ(batches.size(), 1u);
  EXPECT_EQ(batches[0].reason, CloseReason::kDelay);
  EXPECT_EQ(batches[0].closed_at, t0 + absl::Milliseconds(2));
  EXPECT_THAT(Ids(batches[0]), ElementsAre(1, 2));
}

TEST_F(DynamicBatcherTest, DelayCountsFromOldestArrival) {
  Make(Policy(8, absl::Milliseconds(2)));
  const absl::Time t0 = clock_.Now();
  ASSERT_TRUE(Add(1).ok());
  clock_.Advance(absl::Milliseconds(1));
  ASSERT_TRUE(Add(2).ok());
  EXPECT_EQ(batcher_->Pump().next_wakeup, t0 + absl::Milliseconds(2));
  clock_.Advance(absl::Milliseconds(1));
  EXPECT_EQ(batcher_->Pump().batches, 1);
  EXPECT_THAT(Ids(executor_.Take().at(0)), ElementsAre(1, 2));
}

TEST_F(DynamicBatcherTest, ZeroDelaySendsAtOnce) {
  Make(Policy(8, absl::ZeroDuration()));
  ASSERT_TRUE(Add(1).ok());
  EXPECT_EQ(batcher_->Pump().batches, 1);
  EXPECT_EQ(executor_.Take().at(0).reason, CloseReason::kDelay);
}

TEST_F(DynamicBatcherTest, BatchGrowsWhileInstanceIsBusy) {
  Make(Policy(8, absl::Milliseconds(1)));
  ASSERT_TRUE(Add(1).ok());
  clock_.Advance(absl::Milliseconds(1));
  ASSERT_EQ(batcher_->Pump().batches, 1);
  Batch first = std::move(executor_.Take().at(0));
  for (uint64_t id = 2; id <= 6; ++id) ASSERT_TRUE(Add(id).ok());
  clock_.Advance(absl::Milliseconds(5));
  EXPECT_EQ(batcher_->Pump().batches, 0) << "the only instance is busy";
  EXPECT_EQ(batcher_->busy_instances(), 1);
  batcher_->OnBatchDone(first.instance, absl::Milliseconds(6));
  EXPECT_EQ(batcher_->Pump().batches, 1);
  auto batches = executor_.Take();
  EXPECT_THAT(Ids(batches.at(0)), ElementsAre(2, 3, 4, 5, 6));
  EXPECT_EQ(batches[0].reason, CloseReason::kDelay);
}

TEST_F(DynamicBatcherTest, UsesEveryInstance) {
  Make(Policy(4, absl::Milliseconds(1), /*instances=*/3));
  for (uint64_t id = 1; id <= 10; ++id) ASSERT_TRUE(Add(id).ok());
  EXPECT_EQ(batcher_->Pump().batches, 2) << "two full batches; the rest waits for its delay";
  clock_.Advance(absl::Milliseconds(1));
  EXPECT_EQ(batcher_->Pump().batches, 1);
  auto batches = executor_.Take();
  ASSERT_EQ(batches.size(), 3u);
  std::map<int, size_t> size_by_instance;
  for (const Batch& b : batches) size_by_instance[b.instance] = b.requests.size();
  EXPECT_EQ(size_by_instance, (std::map<int, size_t>{{0, 4}, {1, 4}, {2, 2}}));
  EXPECT_EQ(batcher_->busy_instances(), 3);
}

TEST_F(DynamicBatcherTest, RejectsWhenQueueIsFull) {
  BatchPolicy p = Policy(8, absl::Milliseconds(10));
  p.max_queue_size = 2;
  Make(p);
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2).ok());
  absl::Status s = Add(3);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("queue is full"));
  EXPECT_TRUE(Rejection(3).ok()) << "a refused request is not Reject()ed: the caller answers it";
}

TEST_F(DynamicBatcherTest, ExpiresRequestWhoseDeadlinePassesInQueue) {
  Make(Policy(8, absl::Milliseconds(1)));
  ASSERT_TRUE(Add(1).ok());
  clock_.Advance(absl::Milliseconds(1));
  ASSERT_EQ(batcher_->Pump().batches, 1);  // occupies the only instance
  ASSERT_TRUE(Add(2, Priority::kBulk, clock_.Now() + absl::Milliseconds(5)).ok());
  ASSERT_TRUE(Add(3).ok());
  EXPECT_EQ(batcher_->Pump().next_wakeup, clock_.Now() + absl::Milliseconds(5));
  clock_.Advance(absl::Milliseconds(5));
  auto pass = batcher_->Pump();
  EXPECT_EQ(pass.rejected, 1);
  EXPECT_EQ(Rejection(2).code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Rejection(3).ok());
  EXPECT_EQ(batcher_->queue_depth(), 1u);
}

TEST_F(DynamicBatcherTest, RefusesRequestWithPastDeadline) {
  Make(Policy(8, absl::Milliseconds(1)));
  EXPECT_EQ(Add(1, Priority::kBulk, clock_.Now()).code(), absl::StatusCode::kDeadlineExceeded);
}

TEST_F(DynamicBatcherTest, ShedsRequestThatCannotFinishInTime) {
  Make(Policy(2, absl::Milliseconds(1)));
  batcher_->OnBatchDone(0, absl::Milliseconds(10));  // a measured batch of one: 10 ms
  EXPECT_EQ(batcher_->latency_estimate(1), absl::Milliseconds(10));
  EXPECT_EQ(batcher_->latency_estimate(), absl::Milliseconds(20)) << "scaled to a full batch";
  // An idle server runs even a hopeless request: nothing waits behind it.
  EXPECT_TRUE(Add(1, Priority::kBulk, clock_.Now() + absl::Milliseconds(9)).ok());
  // One ahead: its batch holds two, 20 ms.
  absl::Status s = Add(2, Priority::kBulk, clock_.Now() + absl::Milliseconds(19));
  EXPECT_EQ(s.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("cannot finish before its deadline: needs about 20.0 ms "
                                   "(1 request(s) queued ahead, 0 of 1 instance(s) busy)"));
  EXPECT_TRUE(Add(3, Priority::kBulk, clock_.Now() + absl::Milliseconds(21)).ok());
  // Two ahead: a full batch of 20 ms, then its own of one, 10 ms.
  EXPECT_EQ(Add(4, Priority::kBulk, clock_.Now() + absl::Milliseconds(29)).code(),
            absl::StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Add(5, Priority::kBulk, clock_.Now() + absl::Milliseconds(31)).ok());
}

// A batch the executor ran short (requests cancelled or expired while it waited) teaches
// the time of the size that ran, not of the size it closed with.
TEST_F(DynamicBatcherTest, LearnsTheLatencyOfTheRequestsThatRan) {
  Make(Policy(2, absl::Milliseconds(1)));
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2).ok());
  ASSERT_EQ(batcher_->Pump().batches, 1);
  Batch closed = std::move(executor_.Take().at(0));
  ASSERT_EQ(closed.requests.size(), 2u);
  batcher_->OnBatchDone(closed.instance, absl::Milliseconds(10), /*executed=*/1);
  EXPECT_EQ(batcher_->latency_estimate(1), absl::Milliseconds(10));
  EXPECT_EQ(batcher_->latency_estimate(), absl::Milliseconds(20)) << "scaled to a full batch";
}

// A request that finds every instance busy waits for the soonest running batch's expected
// rest before its own.
TEST_F(DynamicBatcherTest, ShedsByTheRunningBatchesRestToo) {
  Make(Policy(2, absl::Milliseconds(1)));
  batcher_->OnBatchDone(0, absl::Milliseconds(10));  // a batch of one: 10 ms, of two: 20
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2).ok());
  ASSERT_EQ(batcher_->Pump().batches, 1);  // full: runs, expected to take 20 ms
  clock_.Advance(absl::Milliseconds(5));
  // 15 ms until the instance is free, then 10 ms.
  EXPECT_EQ(Add(3, Priority::kBulk, clock_.Now() + absl::Milliseconds(24)).code(),
            absl::StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Add(4, Priority::kBulk, clock_.Now() + absl::Milliseconds(26)).ok());
}

// Full batches that ran slowly say little about a lone request: it is judged by the
// (scaled) time of a batch of its own size, and an idle server always runs it, so a
// measurement of its size corrects the estimate. (The single estimate this replaced
// refused every request with a deadline shorter than a full batch's time, for good.)
TEST_F(DynamicBatcherTest, SlowFullBatchesDoNotLockOutLoneRequests) {
  Make(Policy(4, absl::Milliseconds(1)));
  for (uint64_t id = 1; id <= 4; ++id) ASSERT_TRUE(Add(id).ok());
  ASSERT_EQ(batcher_->Pump().batches, 1);
  Batch full = std::move(executor_.Take().at(0));
  batcher_->OnBatchDone(full.instance, absl::Milliseconds(500));
  EXPECT_EQ(batcher_->latency_estimate(), absl::Milliseconds(500));
  EXPECT_EQ(batcher_->latency_estimate(1), absl::Milliseconds(125));
  ASSERT_TRUE(Add(5, Priority::kBulk, clock_.Now() + absl::Milliseconds(200)).ok());
  clock_.Advance(absl::Milliseconds(1));
  ASSERT_EQ(batcher_->Pump().batches, 1);
  Batch lone = std::move(executor_.Take().at(0));
  batcher_->OnBatchDone(lone.instance, absl::Milliseconds(40));
  EXPECT_EQ(batcher_->latency_estimate(1), absl::Milliseconds(40));
  EXPECT_EQ(batcher_->latency_estimate(), absl::Milliseconds(500));
  // A second request behind a queued one is judged by a batch of two: 80 ms, scaled from
  // the nearest measured size.
  ASSERT_TRUE(Add(6).ok());
  EXPECT_EQ(Add(7, Priority::kBulk, clock_.Now() + absl::Milliseconds(79)).code(),
            absl::StatusCode::kDeadlineExceeded);
  EXPECT_TRUE(Add(8, Priority::kBulk, clock_.Now() + absl::Milliseconds(81)).ok());
}

TEST_F(DynamicBatcherTest, ClosesEarlyToMeetDeadline) {
  BatchPolicy p = Policy(8, absl::Milliseconds(10));
  p.initial_latency_estimate = absl::Milliseconds(4);
  Make(p);
  const absl::Time t0 = clock_.Now();
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2, Priority::kBulk, t0 + absl::Milliseconds(6)).ok());
  EXPECT_EQ(batcher_->Pump().next_wakeup, t0 + absl::Milliseconds(2));
  clock_.Advance(absl::Milliseconds(2));
  EXPECT_EQ(batcher_->Pump().batches, 1);
  auto batches = executor_.Take();
  EXPECT_EQ(batches.at(0).reason, CloseReason::kDeadline);
  EXPECT_THAT(Ids(batches[0]), ElementsAre(1, 2));
}

TEST_F(DynamicBatcherTest, LatencyEstimateIsMovingAverage) {
  BatchPolicy p = Policy(8, absl::Milliseconds(1));
  p.latency_ewma_alpha = 0.5;
  Make(p);
  batcher_->OnBatchDone(0, absl::Milliseconds(10));
  batcher_->OnBatchDone(0, absl::Milliseconds(20));
  EXPECT_EQ(batcher_->latency_estimate(1), absl::Milliseconds(15));
}

TEST_F(DynamicBatcherTest, CancelRemovesQueuedRequest) {
  Make(Policy(8, absl::Milliseconds(1)));
  ASSERT_TRUE(Add(1).ok());
  ASSERT_TRUE(Add(2).ok());
  EXPECT_TRUE(batcher_->Cancel(1, absl::CancelledError("client cancelled")));
  EXPECT_EQ(Rejection(1).code(), absl::StatusCode::kCancelled);
  EXPECT_FALSE(batcher_->Cancel(1, absl::CancelledError("again")));
  EXPECT_FALSE(batcher_->Cancel(99, absl::CancelledError("unknown")));
  clock_.Advance(absl::Milliseconds(1));
  batcher_->Pump();
  EXPECT_THAT(Ids(executor_.Take().at(0)), ElementsAre(2));
  EXPECT_FALSE(batcher_->Cancel(2, absl::CancelledError("already batched")));
}

TEST_F(DynamicBatcherTest, StreamFramesGoFirst) {
  Make(Policy(1, absl::ZeroDuration()));
  ASSERT_TRUE(Add(1, Priority::kBulk).ok());
  ASSERT_TRUE(Add(2, Priority::kBulk).ok());
  ASSERT_TRUE(Add(3, Priority::kStream).ok());
  const std::vector<uint64_t> order = DrainOneBatchAtATime(3);
  EXPECT_THAT(order, ElementsAre(3, 1, 2));
}

TEST_F(DynamicBatcherTest, AgingLetsOldBulkRequestsAhead) {
  BatchPolicy p = Policy(1, absl::ZeroDuration());
  p.stream_priority_boost = absl::Milliseconds(50);
  Make(p);
  ASSERT_TRUE(Add(1, Priority::kBulk).ok());
  clock_.Advance(absl::Milliseconds(50));
  ASSERT_TRUE(Add(2, Priority::kStream).ok());  // rank t0 + 0: ties go to the stream
  clock_.Advance(absl::Milliseconds(1));
  ASSERT_TRUE(Add(3, Priority::kStream).ok());  // rank t0 + 1 ms: the bulk request wins
  const std::vector<uint64_t> order = DrainOneBatchAtATime(3);
  EXPECT_THAT(order, ElementsAre(2, 1, 3));
}

TEST_F(DynamicBatcherTest, StopRejectsQueuedAndRefusesNew) {
  Make(Policy(8, absl::Milliseconds(10)));
  ASSERT_TRUE(Add(1).ok());
  batcher_->Stop();
  EXPECT_EQ(Rejection(1).code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(Add(2).code(), absl::StatusCode::kUnavailable);
  batcher_->Stop();  // idempotent
}

// A steady arrival stream against one instance: 1 request every 0.5 ms, 3 ms batches,
// max batch 4, 1 ms delay. Batches settle at the full size, and every request runs.
TEST_F(DynamicBatcherTest, BatchCompositionUnderSteadyLoad) {
  Make(Policy(4, absl::Milliseconds(1)));
  std::map<size_t, int> count_by_size;
  std::map<CloseReason, int> count_by_reason;
  std::optional<absl::Time> busy_until;
  int instance = -1;
  const absl::Duration step = absl::Microseconds(500);
  uint64_t next_id = 1, ran = 0;
  for (int tick = 0; tick < 320; ++tick) {
    if (tick < 160) {
      ASSERT_TRUE(Add(next_id++).ok()) << "tick " << tick;
    }
    if (busy_until && clock_.Now() >= *busy_until) {
      batcher_->OnBatchDone(instance, absl::Milliseconds(3));
      busy_until.reset();
    }
    batcher_->Pump();
    for (Batch& b : executor_.Take()) {
      count_by_size[b.requests.size()]++;
      count_by_reason[b.reason]++;
      ran += b.requests.size();
      instance = b.instance;
      busy_until = clock_.Now() + absl::Milliseconds(3);
    }
    clock_.Advance(step);
  }
  EXPECT_EQ(ran, 160u);
  // The first batch closes by delay with the 3 requests of its first millisecond; then
  // the queue never drains below 4 until the arrivals stop; one straggler is left.
  EXPECT_EQ(count_by_size, (std::map<size_t, int>{{1, 1}, {3, 1}, {4, 39}}));
  EXPECT_EQ(count_by_reason[CloseReason::kFull], 39);
  EXPECT_EQ(count_by_reason[CloseReason::kDelay], 2);
}

// The threaded mode under real concurrency: producers, a canceller and an executor that
// completes batches on its own thread. Every request ends exactly once. No sleeps: the
// test waits on a counter. Only std synchronisation here and in the batcher, which
// ThreadSanitizer sees through (Debian's Abseil is not TSan-instrumented).
TEST(DynamicBatcherThreaded, EveryRequestEndsExactlyOnce) {
  constexpr int kProducers = 4, kPerProducer = 150;
  constexpr int kTotal = kProducers * kPerProducer;
  MonotonicClock clock;
  std::mutex mu;
  std::condition_variable all_ended;
  int ended = 0;
  std::vector<int> ends(kTotal + 1, 0);
  std::function<void(uint64_t)> end = [&](uint64_t id) {
    std::lock_guard<std::mutex> lock(mu);
    ++ends[id];
    if (++ended == kTotal) all_ended.notify_all();
  };

  class Req : public Request {
   public:
    Req(uint64_t id, Priority p, std::function<void(uint64_t)>* end)
        : Request(id, p, absl::InfiniteFuture()), end_(end) {}
    void Reject(const absl::Status&) override { (*end_)(id()); }
    std::function<void(uint64_t)>* end_;
  };

  // Runs each batch on its own thread, as the daemon's instance threads do.
  class ThreadExecutor : public Executor {
   public:
    explicit ThreadExecutor(std::function<void(uint64_t)>* end) : end_(end) {}
    void Execute(Batch batch) override {
      {
        std::lock_guard<std::mutex> lock(mu_);
        pending_.push_back(std::move(batch));
      }
      cv_.notify_one();
    }
    void Run(DynamicBatcher* batcher) {
      std::unique_lock<std::mutex> lock(mu_);
      while (true) {
        cv_.wait(lock, [this] { return stop_ || !pending_.empty(); });
        if (pending_.empty()) return;
        std::vector<Batch> work;
        work.swap(pending_);
        lock.unlock();
        for (Batch& b : work) {
          for (auto& r : b.requests) (*end_)(r->id());
          batcher->OnBatchDone(b.instance, absl::Microseconds(100));
        }
        lock.lock();
      }
    }
    void StopRunning() {
      {
        std::lock_guard<std::mutex> lock(mu_);
        stop_ = true;
      }
      cv_.notify_one();
    }

   private:
    std::function<void(uint64_t)>* end_;
    std::mutex mu_;
    std::condition_variable cv_;
    std::vector<Batch> pending_;
    bool stop_ = false;
  };

  ThreadExecutor executor(&end);
  BatchPolicy policy;
  policy.max_batch_size = 8;
  policy.max_queue_delay = absl::Microseconds(200);
  policy.max_queue_size = 10000;
  policy.n_instances = 2;
  auto created = DynamicBatcher::Create(
      {.policy = policy, .clock = &clock, .executor = &executor, .start_thread = true});
  ASSERT_TRUE(created.ok());
  DynamicBatcher* batcher = created->get();
  std::thread exec_thread([&] { executor.Run(batcher); });

  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers; ++p) {
    producers.emplace_back([&, p] {
      for (int i = 0; i < kPerProducer; ++i) {
        const uint64_t id = 1 + p * kPerProducer + i;
        std::unique_ptr<Request> r =
            std::make_unique<Req>(id, (i % 3 == 0) ? Priority::kStream : Priority::kBulk, &end);
        ASSERT_TRUE(batcher->Enqueue(r).ok());
        if (i % 7 == 0) batcher->Cancel(id, absl::CancelledError("test"));
      }
    });
  }
  for (auto& t : producers) t.join();
  {
    std::unique_lock<std::mutex> lock(mu);
    all_ended.wait(lock, [&] { return ended == kTotal; });
  }
  executor.StopRunning();
  exec_thread.join();
  batcher->Stop();
  std::lock_guard<std::mutex> lock(mu);
  for (int id = 1; id <= kTotal; ++id) EXPECT_EQ(ends[id], 1) << "request " << id;
  EXPECT_EQ(batcher->InFlightCount(), 0u);
}

// The production clock: starts at the wall clock, then only moves forward, with real time.
TEST(MonotonicClock, StartsAtTheWallClockAndNeverGoesBack) {
  const absl::Time before = absl::Now();
  MonotonicClock clock;
  absl::Time last = clock.Now();
  EXPECT_GE(last, before);
  EXPECT_LE(last - before, absl::Seconds(1));
  for (int i = 0; i < 10000; ++i) {
    const absl::Time t = clock.Now();
    ASSERT_GE(t, last);
    last = t;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_GE(clock.Now() - last, absl::Milliseconds(20));
}

}  // namespace
}  // namespace potamoi::server::batcher
