// Load-test bookkeeping for `potamoi-client bench`: one record per request, summaries of
// a time window (throughput, latency percentiles, the server's own timing breakdown,
// errors by status code, energy, goodput), the stability rule for measurement windows,
// and the sweep / arrival-schedule parsers.
//
// Usage:
//   Recorder rec;                              // shared by the load threads
//   rec.Add(record);
//   std::vector<RequestRecord> w = rec.Between(t0, t1);
//   Summary s = Summarize(w, seconds(t1 - t0), /*slo_ms=*/100);
//   bool stable = IsStable(window_summaries, /*pct=*/10, /*count=*/3);
//
// Recorder is thread-safe (a mutex); everything else is a pure function or value type.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"

namespace potamoi::client::bench {

using Clock = std::chrono::steady_clock;

struct RequestRecord {
  Clock::time_point scheduled;  // closed loop: = sent
  Clock::time_point sent;
  Clock::time_point done;
  int status_code = 0;   // grpc::StatusCode / google.rpc.Code
  bool dropped = false;  // stream frame superseded (DROP_POLICY_LATEST_ONLY)
  // Server-side timings from the response (OK only).
  double queue_ms = 0, preprocess_ms = 0, inference_ms = 0, postprocess_ms = 0, total_ms = 0;
  int batch_size = 0;
  double energy_joules = 0;

  // Latency as the client saw it, from the scheduled send time (open loop) or the actual
  // send time (closed loop, where the two are equal).
  double latency_ms() const {
    return std::chrono::duration<double, std::milli>(done - scheduled).count();
  }
};

class Recorder {
 public:
  void Add(const RequestRecord& r);
  // Records with `done` in [from, to), in completion order.
  std::vector<RequestRecord> Between(Clock::time_point from, Clock::time_point to) const;
  size_t size() const;

 private:
  mutable std::mutex mu_;
  std::vector<RequestRecord> records_ ABSL_GUARDED_BY(mu_);  // ordered by `done`
};

struct Percentiles {
  double p50 = 0, p90 = 0, p95 = 0, p99 = 0, mean = 0, min = 0, max = 0;
};
// Linear interpolation between closest ranks (numpy.percentile's default). Zeros for none.
Percentiles ComputePercentiles(std::vector<double> values);

struct Summary {
  double seconds = 0;
  int64_t completed = 0;  // every answered request, whatever its status
  int64_t ok = 0;         // answered with a result
  int64_t dropped = 0;    // stream frames superseded (latest-only); neither ok nor errors
  int64_t within_slo = 0;
  double throughput_rps = 0;  // ok per second
  double goodput_rps = 0;     // ok with latency <= slo_ms, per second (= throughput without an SLO)
  Percentiles latency_ms;     // over ok
  // Means over ok requests of the server's Timings.
  double queue_ms = 0, preprocess_ms = 0, inference_ms = 0, postprocess_ms = 0;
  double server_total_ms = 0, batch_size = 0;
  double energy_joules = 0;               // mean per answered request
  std::map<std::string, int64_t> errors;  // status name -> count (non-OK only)
};

// slo_ms <= 0: no SLO (goodput = throughput, within_slo = answered).
Summary Summarize(const std::vector<RequestRecord>& records, double seconds, double slo_ms);

// "OK", "UNAVAILABLE", "RESOURCE_EXHAUSTED", ... for a gRPC status code number.
std::string StatusCodeName(int code);

// True when the last `count` windows all have throughput and p50 latency within `pct`
// percent of those windows' mean (perf_analyzer's rule). False with fewer windows.
bool IsStable(const std::vector<Summary>& windows, double pct, int count);

// "1:16:2" -> 1, 3, 5, ..., 15 (start:end:step, end inclusive when reached); "1,2,4,8" ->
// the list; "4" -> {4}. InvalidArgument for a malformed spec, step <= 0, end < start or a
// value below `min_value`.
absl::StatusOr<std::vector<double>> ParseSweep(const std::string& spec, double min_value);

// Send times (seconds from the start) for an open-loop run at `rate` per second: evenly
// spaced ("constant") or with exponential gaps ("poisson", seeded).
class ArrivalSchedule {
 public:
  // InvalidArgument for rate <= 0 or an unknown kind.
  static absl::StatusOr<ArrivalSchedule> Create(const std::string& kind, double rate,
                                                uint64_t seed);
  // The next send offset in seconds; strictly increasing for "constant".
  double Next();

 private:
  ArrivalSchedule(bool poisson, double rate, uint64_t seed)
      : poisson_(poisson), rate_(rate), rng_(seed), gap_(rate) {}
  bool poisson_;
  double rate_;
  std::mt19937_64 rng_;
  std::exponential_distribution<double> gap_;
  int64_t index_ = 0;
  double t_ = 0;
};

}  // namespace potamoi::client::bench
