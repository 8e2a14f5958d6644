// Drives one load level against a server and measures it, for `potamoi-client bench`.
//
// Two ways to offer load (as in perf_analyzer / ghz):
//   * closed loop, `concurrency` N: N workers each send a request, wait for its answer,
//     send the next (unary), or N streams each with one frame in flight (stream);
//   * open loop, `rate` R per second with constant or Poisson arrivals: requests are sent
//     at their scheduled times whether or not earlier ones have been answered (at most
//     max_inflight outstanding; beyond that a send waits and counts as late), and latency
//     is measured from the SCHEDULED time, so server stalls are not hidden by a client
//     that slows down with it (no coordinated omission).
//
// A level runs a warm-up, then measurement windows of window_s until the last
// stable_windows agree within stability_pct (throughput and p50), or max_windows, or
// max_duration_s, or max_requests run out. The level's figures are those of the last
// stable_windows windows (fewer when it ended early), with `stable` telling which case.
//
// Usage:
//   Workload w = ...;  // prepared requests / frames
//   LevelResult r = RunLevel(conn, w, LevelSpec::Closed(4), options, progress_fn);
//
// Thread-safety: RunLevel blocks the caller and owns its worker threads; `conn` and
// `workload` must outlive it and are only read.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/bench/stats.h"
#include "client/rpc/connection.h"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::client::bench {

struct Workload {
  std::vector<v1::GroundRequest> requests;  // unary mode, used round-robin
  std::vector<v1::Frame> frames;            // stream mode, used round-robin
  v1::StreamConfig stream_config;           // stream mode, sent first on every stream
};

struct LevelSpec {
  bool open_loop = false;
  int concurrency = 1;                // closed loop: workers; open-loop stream: streams
  double rate = 0;                    // open loop: requests (frames) per second
  std::string arrivals = "constant";  // open loop: constant | poisson

  static LevelSpec Closed(int concurrency);
  static LevelSpec Open(double rate, std::string arrivals, int streams = 1);
  std::string Label() const;  // "c=4" or "r=20/s"
};

struct LoadOptions {
  bool streaming = false;
  double warmup_s = 2;
  double window_s = 2;
  double stability_pct = 10;
  int stable_windows = 3;
  int max_windows = 10;
  double max_duration_s = 60;  // per level, warm-up included
  int64_t max_requests = 0;    // per level, warm-up included; 0 = bounded by time only
  int max_inflight = 256;      // open loop
  double drain_s = 5;          // at the end, how long to wait for outstanding answers
  uint64_t seed = 1;           // Poisson arrivals
  double slo_ms = 0;           // goodput threshold; 0 = none
};

struct LevelResult {
  LevelSpec spec;
  Summary summary;  // over the measured windows
  int windows = 0;  // measurement windows run
  int measured_windows = 0;
  bool stable = false;
  int64_t sent = 0;      // requests sent in the whole level
  int64_t late = 0;      // open loop: sent more than 1 ms after their scheduled time
  double elapsed_s = 0;  // the whole level, warm-up included
};

// fraction of the level done (by time), and a short status text.
using ProgressFn = std::function<void(double, const std::string&)>;

// InvalidArgument when `spec` cannot run under `options`: concurrency < 1, rate <= 0,
// unknown arrivals, open-loop streams more than max_inflight, max duration <= 0.
absl::Status CheckLevel(const LevelSpec& spec, const LoadOptions& options);

// CheckLevel's errors, or InvalidArgument for an empty workload for the mode; otherwise
// the measured level (errors are in its summary).
absl::StatusOr<LevelResult> RunLevel(rpc::Connection& conn, const Workload& workload,
                                     const LevelSpec& spec, const LoadOptions& options,
                                     const ProgressFn& progress = nullptr);

}  // namespace potamoi::client::bench
