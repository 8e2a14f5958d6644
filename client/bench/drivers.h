// Load drivers behind RunLevel (load_generator.h): each one issues requests on its own
// threads, records every answer in a Recorder, and stops on request.
//
// Contract: Start() once, then Stop() once (blocks until every worker has exited and every
// outstanding call has been answered or cancelled after `drain_s`). finished() turns true
// when the request budget is spent and nothing is outstanding.
//
// Thread-safety: Start/Stop from one controlling thread; sent()/late()/finished() from any.
#pragma once

#include <atomic>
#include <memory>

#include "client/bench/load_generator.h"
#include "client/bench/stats.h"
#include "client/rpc/connection.h"

namespace potamoi::client::bench::internal {

// A shared request budget: max_requests, or unbounded when <= 0.
class Budget {
 public:
  explicit Budget(int64_t max_requests) : left_(max_requests > 0 ? max_requests : -1) {}
  // True when one more request may be sent (and takes it).
  bool TryTake() {
    if (left_.load(std::memory_order_relaxed) < 0) return true;
    int64_t v = left_.load(std::memory_order_relaxed);
    while (v > 0 && !left_.compare_exchange_weak(v, v - 1)) {
    }
    return v > 0;
  }
  bool spent() const { return left_.load() == 0; }

 private:
  std::atomic<int64_t> left_;
};

class Driver {
 public:
  virtual ~Driver() = default;
  virtual void Start() = 0;
  virtual void Stop() = 0;
  int64_t sent() const { return sent_.load(); }
  int64_t late() const { return late_.load(); }
  bool finished() const { return budget_.spent() && outstanding_.load() == 0; }

 protected:
  Driver(rpc::Connection& conn, const Workload& w, const LoadOptions& o, Recorder& rec)
      : conn_(conn), workload_(w), options_(o), recorder_(rec), budget_(o.max_requests) {}

  // Takes one request of the budget, counted outstanding from this moment, so that
  // finished() cannot turn true between the take and the send. The caller decrements
  // outstanding_ when the request is answered, or when it gives the request up unsent.
  bool Reserve() {
    ++outstanding_;
    if (budget_.TryTake()) return true;
    --outstanding_;
    return false;
  }

  rpc::Connection& conn_;
  const Workload& workload_;
  const LoadOptions& options_;
  Recorder& recorder_;
  Budget budget_;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> sent_{0}, late_{0}, outstanding_{0};
};

std::unique_ptr<Driver> MakeClosedUnaryDriver(rpc::Connection& conn, const Workload& w,
                                              const LevelSpec& spec, const LoadOptions& o,
                                              Recorder& rec);
std::unique_ptr<Driver> MakeOpenUnaryDriver(rpc::Connection& conn, const Workload& w,
                                            const LevelSpec& spec, const LoadOptions& o,
                                            Recorder& rec);
std::unique_ptr<Driver> MakeClosedStreamDriver(rpc::Connection& conn, const Workload& w,
                                               const LevelSpec& spec, const LoadOptions& o,
                                               Recorder& rec);
std::unique_ptr<Driver> MakeOpenStreamDriver(rpc::Connection& conn, const Workload& w,
                                             const LevelSpec& spec, const LoadOptions& o,
                                             Recorder& rec);

// Fills the server-side fields of `rec` from an answered request.
void FillFromResponse(const v1::GroundResponse& resp, RequestRecord* rec);

}  // namespace potamoi::client::bench::internal
