// Estimated power and energy of the daemon, and each batch's share of it.
//
// Two sources, chosen at start (mode "auto" tries RAPL first):
//   rapl       package energy counters from powercap sysfs (rapl_reader.h);
//   cpu_model  E = idle_watts * wall seconds + watts_per_busy_core * CPU seconds, where CPU
//              seconds are the whole process's user+system time. The engine's intra-op
//              threads are not visible to the server one by one, so the process time is
//              used: it is the engine threads' time plus the (small) gRPC, preprocessing
//              and metrics overhead.
// A polling thread (after Triton's Metrics::StartPollingThread) samples the source every
// poll_interval and reports {source, watts, joules} to a callback (the metrics). After
// failure_threshold consecutive RAPL read failures it logs a warning and switches to
// cpu_model for good, instead of failing.
//
// Batch attribution: BeginBatch/EndBatch bracket each batch. With k batches running at
// once, each is charged 1/k of the energy while they overlap:
//   E_batch = (E(t1) - E(t0)) * S / (t1 - t0),  S = integral over [t0, t1] of 1/k(t) dt,
// which is exact for constant power and never counts energy twice. The service divides
// E_batch evenly among the batch's requests.
//
// Thread-safety: all methods are thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/power/rapl_reader.h"

namespace potamoi::server::power {

enum class PowerSource { kRapl, kCpuModel };
const char* Name(PowerSource source);  // "rapl" | "cpu_model"

struct PowerOptions {
  std::string mode = "auto";  // "auto" | "rapl" | "cpu_model"
  std::string sysfs_root = "/sys/class/powercap";
  double watts_per_busy_core = 10.0;
  double idle_watts = 0.0;
  absl::Duration poll_interval = absl::Seconds(1);
  int failure_threshold = 3;
  bool start_thread = true;  // false: call Poll() yourself (tests)
  // Injected for tests; default: absl::Now and ProcessCpuSeconds.
  std::function<absl::Time()> now;
  std::function<double()> cpu_seconds;
};

struct PowerSample {
  PowerSource source = PowerSource::kCpuModel;
  double watts = 0;         // average over the interval since the previous sample
  double joules_delta = 0;  // energy in that interval
  double joules_total = 0;  // since start
};

class PowerMonitor {
 public:
  // InvalidArgument for a bad mode or negative watts; with mode "rapl" the RAPL error
  // (NotFound / PermissionDenied) when it cannot be read.
  static absl::StatusOr<std::unique_ptr<PowerMonitor>> Create(
      const PowerOptions& options, std::function<void(const PowerSample&)> on_sample = {});
  ~PowerMonitor();  // Stop()s

  // Samples the source now and reports to the callback; the polling thread calls this.
  PowerSample Poll();
  void Stop();

  PowerSource source() const;
  // Estimated energy since start in joules, read from the source now.
  double EnergyJoules();

  struct BatchToken {
    absl::Time start;
    double share_start = 0;  // the overlap integral S at start, seconds
    double joules_start = 0;
  };
  BatchToken BeginBatch();
  // Joules attributed to the batch begun with `token` (>= 0).
  double EndBatch(const BatchToken& token);

 private:
  PowerMonitor(const PowerOptions& options, std::function<void(const PowerSample&)> on_sample,
               std::unique_ptr<RaplReader> rapl);
  double EnergyJoulesLocked(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void AdvanceShareLocked(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void PollingThread();

  const PowerOptions options_;
  const std::function<void(const PowerSample&)> on_sample_;
  const absl::Time start_;
  const double cpu_start_;

  mutable absl::Mutex mu_;
  std::unique_ptr<RaplReader> rapl_ ABSL_GUARDED_BY(mu_);  // null: cpu_model
  double rapl_joules_ ABSL_GUARDED_BY(mu_) = 0;            // accumulated from RAPL deltas
  double model_offset_ ABSL_GUARDED_BY(mu_) = 0;           // energy before a switch to cpu_model
  int failures_ ABSL_GUARDED_BY(mu_) = 0;
  double last_total_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time last_poll_ ABSL_GUARDED_BY(mu_);
  // Batch attribution.
  int active_batches_ ABSL_GUARDED_BY(mu_) = 0;
  absl::Time share_updated_ ABSL_GUARDED_BY(mu_);
  double share_seconds_ ABSL_GUARDED_BY(mu_) = 0;

  absl::Mutex stop_mu_;
  bool stopping_ ABSL_GUARDED_BY(stop_mu_) = false;
  std::thread thread_;
};

}  // namespace potamoi::server::power
