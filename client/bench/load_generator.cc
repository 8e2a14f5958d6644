#include "client/bench/load_generator.h"

#include <algorithm>
#include <cstdio>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/bench/drivers.h"

namespace potamoi::client::bench {
namespace {

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

Clock::duration FromSeconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

std::unique_ptr<internal::Driver> MakeDriver(rpc::Connection& conn, const Workload& w,
                                             const LevelSpec& spec, const LoadOptions& o,
                                             Recorder& rec) {
  if (o.streaming) {
    return spec.open_loop ? internal::MakeOpenStreamDriver(conn, w, spec, o, rec)
                          : internal::MakeClosedStreamDriver(conn, w, spec, o, rec);
  }
  return spec.open_loop ? internal::MakeOpenUnaryDriver(conn, w, spec, o, rec)
                        : internal::MakeClosedUnaryDriver(conn, w, spec, o, rec);
}

// Sleeps until `until`, the level's hard end, or the driver running out of budget.
// Returns false when the level must end (hard end or budget spent).
bool WaitFor(const internal::Driver& d, Clock::time_point until, Clock::time_point hard_end) {
  while (true) {
    const auto now = Clock::now();
    if (now >= hard_end || d.finished()) return false;
    if (now >= until) return true;
    std::this_thread::sleep_for(
        std::min<Clock::duration>({std::chrono::milliseconds(20), until - now, hard_end - now}));
  }
}

}  // namespace

LevelSpec LevelSpec::Closed(int concurrency) {
  LevelSpec s;
  s.concurrency = concurrency;
  return s;
}

LevelSpec LevelSpec::Open(double rate, std::string arrivals, int streams) {
  LevelSpec s;
  s.open_loop = true;
  s.rate = rate;
  s.arrivals = std::move(arrivals);
  s.concurrency = streams;
  return s;
}

std::string LevelSpec::Label() const {
  if (!open_loop) return absl::StrCat("c=", concurrency);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", rate);
  return absl::StrCat("r=", buf, "/s");
}

absl::Status CheckLevel(const LevelSpec& spec, const LoadOptions& options) {
  if (spec.concurrency < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("concurrency must be >= 1, got ", spec.concurrency));
  }
  if (spec.open_loop) {
    absl::StatusOr<ArrivalSchedule> s = ArrivalSchedule::Create(spec.arrivals, spec.rate, 0);
    if (!s.ok()) return s.status();
    // Each stream keeps at least one frame in flight, so more streams than the bound
    // would exceed it.
    if (options.streaming && spec.concurrency > options.max_inflight) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--streams ", spec.concurrency, " exceeds --max-inflight ", options.max_inflight));
    }
  }
  if (!(options.max_duration_s > 0)) return absl::InvalidArgumentError("max duration must be > 0");
  return absl::OkStatus();
}

absl::StatusOr<LevelResult> RunLevel(rpc::Connection& conn, const Workload& workload,
                                     const LevelSpec& spec, const LoadOptions& options,
                                     const ProgressFn& progress) {
  if (absl::Status s = CheckLevel(spec, options); !s.ok()) return s;
  if (options.streaming ? workload.frames.empty() : workload.requests.empty()) {
    return absl::InvalidArgumentError("no inputs to send");
  }
  LevelResult result;
  result.spec = spec;
  Recorder recorder;
  std::unique_ptr<internal::Driver> driver = MakeDriver(conn, workload, spec, options, recorder);
  const Clock::time_point start = Clock::now();
  const Clock::time_point hard_end = start + FromSeconds(options.max_duration_s);
  auto report = [&](const std::string& text) {
    if (progress)
      progress(std::min(1.0, Seconds(Clock::now() - start) / options.max_duration_s), text);
  };
  driver->Start();

  report(absl::StrCat(spec.Label(), " warm-up"));
  bool go_on = WaitFor(*driver, start + FromSeconds(options.warmup_s), hard_end);
  std::vector<Summary> windows;
  std::vector<std::pair<Clock::time_point, Clock::time_point>> bounds;
  while (go_on && static_cast<int>(windows.size()) < options.max_windows) {
    const Clock::time_point w_start = Clock::now();
    go_on = WaitFor(*driver, w_start + FromSeconds(options.window_s), hard_end);
    const Clock::time_point w_end = Clock::now();
    // A window cut short by the hard end or the budget still counts if it is not tiny.
    if (!go_on && Seconds(w_end - w_start) < 0.25 * options.window_s && !windows.empty()) break;
    windows.push_back(
        Summarize(recorder.Between(w_start, w_end), Seconds(w_end - w_start), options.slo_ms));
    bounds.emplace_back(w_start, w_end);
    char text[128];
    std::snprintf(text, sizeof(text), "%s window %zu/%d  %.1f req/s  p50 %.1f ms",
                  spec.Label().c_str(), windows.size(), options.max_windows,
                  windows.back().throughput_rps, windows.back().latency_ms.p50);
    report(text);
    if (IsStable(windows, options.stability_pct, options.stable_windows)) {
      result.stable = true;
      break;
    }
  }
  // A level that ended inside its warm-up (tiny budget) is measured over what it did.
  const Clock::time_point measured_end = bounds.empty() ? Clock::now() : bounds.back().second;
  driver->Stop();
  result.windows = static_cast<int>(windows.size());
  result.measured_windows = std::min(result.windows, std::max(1, options.stable_windows));
  Clock::time_point m_start = start;
  if (!bounds.empty()) m_start = bounds[bounds.size() - result.measured_windows].first;
  result.summary = Summarize(recorder.Between(m_start, measured_end),
                             Seconds(measured_end - m_start), options.slo_ms);
  result.sent = driver->sent();
  result.late = driver->late();
  result.elapsed_s = Seconds(Clock::now() - start);
  return result;
}

}  // namespace potamoi::client::bench
