// Unary Ground load: closed loop (N blocking workers) and open loop (a dispatcher that
// sends on the callback API at scheduled times).
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "client/bench/drivers.h"

namespace potamoi::client::bench::internal {

void FillFromResponse(const v1::GroundResponse& resp, RequestRecord* rec) {
  const v1::Timings& t = resp.timings();
  rec->queue_ms = t.queue_ms();
  rec->preprocess_ms = t.preprocess_ms();
  rec->inference_ms = t.inference_ms();
  rec->postprocess_ms = t.postprocess_ms();
  rec->total_ms = t.total_ms();
  rec->batch_size = static_cast<int>(t.batch_size());
  rec->energy_joules = resp.energy_joules();
}

namespace {

class ClosedUnaryDriver : public Driver {
 public:
  ClosedUnaryDriver(rpc::Connection& conn, const Workload& w, const LevelSpec& spec,
                    const LoadOptions& o, Recorder& rec)
      : Driver(conn, w, o, rec), concurrency_(spec.concurrency) {}

  void Start() override {
    for (int i = 0; i < concurrency_; ++i) threads_.emplace_back([this] { Work(); });
  }

  // As the open loop: the calls still out get drain_s, then are cancelled (a blocking
  // call without a deadline would otherwise hold the level past its time bound).
  void Stop() override {
    {
      std::unique_lock<std::mutex> lock(mu_);
      stop_ = true;
      const auto drain_until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(options_.drain_s));
      idle_.wait_until(lock, drain_until, [this] { return live_.empty(); });
      for (grpc::ClientContext* c : live_) c->TryCancel();
    }
    for (auto& t : threads_) t.join();
  }

 private:
  void Work() {
    while (!stop_.load() && Reserve()) {
      const uint64_t i = next_.fetch_add(1);
      const v1::GroundRequest& req = workload_.requests[i % workload_.requests.size()];
      grpc::ClientContext ctx;
      conn_.ConfigureContext(&ctx);
      {
        // Under mu_, so that Stop either sees this call (and can cancel it) or this
        // worker sees the stop.
        std::lock_guard<std::mutex> lock(mu_);
        if (stop_.load()) {
          --outstanding_;
          return;
        }
        live_.insert(&ctx);
      }
      v1::GroundResponse resp;
      RequestRecord rec;
      ++sent_;
      rec.scheduled = rec.sent = Clock::now();
      const grpc::Status s = conn_.NextStub()->Ground(&ctx, req, &resp);
      rec.done = Clock::now();
      rec.status_code = s.error_code();
      if (s.ok()) FillFromResponse(resp, &rec);
      recorder_.Add(rec);
      --outstanding_;
      {
        std::lock_guard<std::mutex> lock(mu_);
        live_.erase(&ctx);
      }
      idle_.notify_all();
    }
  }

  const int concurrency_;
  std::atomic<uint64_t> next_{0};
  std::vector<std::thread> threads_;
  std::mutex mu_;
  std::condition_variable idle_;
  std::set<grpc::ClientContext*> live_;  // calls out now
};

class OpenUnaryDriver : public Driver {
 public:
  OpenUnaryDriver(rpc::Connection& conn, const Workload& w, const LoadOptions& o, Recorder& rec,
                  ArrivalSchedule schedule)
      : Driver(conn, w, o, rec), schedule_(std::move(schedule)) {}

  void Start() override {
    dispatcher_ = std::thread([this] { Dispatch(); });
  }

  void Stop() override {
    {
      // Under mu_: the dispatcher tests stop_ under it before it waits, so the notify
      // cannot fall between its test and its wait.
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    dispatcher_.join();
    std::unique_lock<std::mutex> lock(mu_);
    const auto drain_until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(options_.drain_s));
    cv_.wait_until(lock, drain_until, [this] { return in_flight_.empty(); });
    for (Call* c : in_flight_) c->ctx.TryCancel();
    cv_.wait(lock, [this] { return in_flight_.empty(); });
  }

 private:
  struct Call {
    grpc::ClientContext ctx;
    v1::GroundResponse resp;
    RequestRecord rec;
  };

  void Dispatch() {
    const Clock::time_point t0 = Clock::now();
    uint64_t i = 0;
    while (!stop_.load()) {
      const auto scheduled = t0 + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(schedule_.Next()));
      {
        std::unique_lock<std::mutex> lock(mu_);
        // Sleep until the send time (woken early only by Stop).
        cv_.wait_until(lock, scheduled, [this] { return stop_.load(); });
        if (stop_.load()) return;
        // Bound the outstanding calls; a send held up here is late, and its latency
        // still counts from `scheduled`.
        cv_.wait(lock, [this] {
          return stop_.load() || static_cast<int>(in_flight_.size()) < options_.max_inflight;
        });
        if (stop_.load()) return;
      }
      if (!Reserve()) return;
      Send(workload_.requests[i++ % workload_.requests.size()], scheduled);
    }
  }

  void Send(const v1::GroundRequest& req, Clock::time_point scheduled) {
    Call* call = new Call;
    conn_.ConfigureContext(&call->ctx);
    call->rec.scheduled = scheduled;
    {
      std::lock_guard<std::mutex> lock(mu_);
      in_flight_.insert(call);
    }
    ++sent_;
    call->rec.sent = Clock::now();
    if (call->rec.sent - scheduled > std::chrono::milliseconds(1)) ++late_;
    conn_.NextStub()->async()->Ground(&call->ctx, &req, &call->resp,
                                      [this, call](grpc::Status s) { Done(call, s); });
  }

  // Runs on a gRPC callback thread.
  void Done(Call* call, const grpc::Status& s) {
    call->rec.done = Clock::now();
    call->rec.status_code = s.error_code();
    if (s.ok()) FillFromResponse(call->resp, &call->rec);
    recorder_.Add(call->rec);
    {
      // Notify under the lock: once it is released Stop() may return and destroy `this`.
      std::lock_guard<std::mutex> lock(mu_);
      in_flight_.erase(call);
      --outstanding_;
      cv_.notify_all();
    }
    delete call;
  }

  ArrivalSchedule schedule_;
  std::thread dispatcher_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::set<Call*> in_flight_ ABSL_GUARDED_BY(mu_);
};

}  // namespace

std::unique_ptr<Driver> MakeClosedUnaryDriver(rpc::Connection& conn, const Workload& w,
                                              const LevelSpec& spec, const LoadOptions& o,
                                              Recorder& rec) {
  return std::make_unique<ClosedUnaryDriver>(conn, w, spec, o, rec);
}

std::unique_ptr<Driver> MakeOpenUnaryDriver(rpc::Connection& conn, const Workload& w,
                                            const LevelSpec& spec, const LoadOptions& o,
                                            Recorder& rec) {
  // RunLevel has validated rate and arrivals.
  auto schedule = ArrivalSchedule::Create(spec.arrivals, spec.rate, o.seed);
  return std::make_unique<OpenUnaryDriver>(conn, w, o, rec, *std::move(schedule));
}

}  // namespace potamoi::client::bench::internal
