#include "server/power/power_monitor.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "server/power/process_stats.h"
#include "spdlog/spdlog.h"

namespace potamoi::server::power {
namespace {

double DefaultCpuSeconds() {
  auto s = ProcessCpuSeconds();
  return s.ok() ? *s : 0.0;
}

}  // namespace

const char* Name(PowerSource source) { return source == PowerSource::kRapl ? "rapl" : "cpu_model"; }

absl::StatusOr<std::unique_ptr<PowerMonitor>> PowerMonitor::Create(
    const PowerOptions& options_in, std::function<void(const PowerSample&)> on_sample) {
  PowerOptions options = options_in;
  if (options.mode != "auto" && options.mode != "rapl" && options.mode != "cpu_model") {
    return absl::InvalidArgumentError(
        absl::StrCat("power source must be auto, rapl or cpu_model; got '", options.mode, "'"));
  }
  if (!std::isfinite(options.watts_per_busy_core) || !std::isfinite(options.idle_watts) ||
      options.watts_per_busy_core < 0 || options.idle_watts < 0) {
    return absl::InvalidArgumentError("power model watts must be finite and >= 0");
  }
  if (options.poll_interval <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError("power poll interval must be > 0");
  }
  if (!options.now) options.now = [] { return absl::Now(); };
  if (!options.cpu_seconds) options.cpu_seconds = DefaultCpuSeconds;

  std::unique_ptr<RaplReader> rapl;
  if (options.mode != "cpu_model") {
    auto opened = RaplReader::Open(options.sysfs_root);
    if (opened.ok()) {
      rapl = std::move(*opened);
      spdlog::info("power: RAPL energy counters: {}", absl::StrJoin(rapl->domain_names(), ", "));
    } else if (options.mode == "rapl") {
      return opened.status();
    } else {
      spdlog::info(
          "power: RAPL unavailable ({}); using the CPU model ({} W per busy core + {} W "
          "idle)",
          std::string(opened.status().message()), options.watts_per_busy_core, options.idle_watts);
    }
  }
  std::unique_ptr<PowerMonitor> monitor(
      new PowerMonitor(options, std::move(on_sample), std::move(rapl)));
  if (options.start_thread)
    monitor->thread_ = std::thread([m = monitor.get()] { m->PollingThread(); });
  return monitor;
}

PowerMonitor::PowerMonitor(const PowerOptions& options,
                           std::function<void(const PowerSample&)> on_sample,
                           std::unique_ptr<RaplReader> rapl)
    : options_(options),
      on_sample_(std::move(on_sample)),
      start_(options.now()),
      cpu_start_(options.cpu_seconds()),
      rapl_(std::move(rapl)),
      last_poll_(start_),
      share_updated_(start_) {}

PowerMonitor::~PowerMonitor() { Stop(); }

void PowerMonitor::Stop() {
  {
    absl::MutexLock lock(&stop_mu_);
    stopping_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

PowerSource PowerMonitor::source() const {
  absl::MutexLock lock(&mu_);
  return rapl_ ? PowerSource::kRapl : PowerSource::kCpuModel;
}

double PowerMonitor::EnergyJoulesLocked(absl::Time now) {
  if (rapl_) {
    auto delta = rapl_->ReadDeltaJoules();
    if (delta.ok()) {
      failures_ = 0;
      rapl_joules_ += *delta;
      return rapl_joules_;
    }
    if (++failures_ < options_.failure_threshold) return rapl_joules_;
    spdlog::warn("power: RAPL read failed {} times in a row ({}); switching to the CPU model",
                 failures_, std::string(delta.status().message()));
    rapl_.reset();
    // Continue the total from where RAPL left it, so the counter stays monotonic.
    model_offset_ =
        rapl_joules_ - (options_.idle_watts * absl::ToDoubleSeconds(now - start_) +
                        options_.watts_per_busy_core * (options_.cpu_seconds() - cpu_start_));
  }
  const double wall = absl::ToDoubleSeconds(now - start_);
  const double cpu = std::max(0.0, options_.cpu_seconds() - cpu_start_);
  return model_offset_ + options_.idle_watts * wall + options_.watts_per_busy_core * cpu;
}

double PowerMonitor::EnergyJoules() {
  absl::MutexLock lock(&mu_);
  return EnergyJoulesLocked(options_.now());
}

PowerSample PowerMonitor::Poll() {
  PowerSample sample;
  {
    absl::MutexLock lock(&mu_);
    const absl::Time now = options_.now();
    const double total = std::max(last_total_, EnergyJoulesLocked(now));
    const double dt = absl::ToDoubleSeconds(now - last_poll_);
    sample.source = rapl_ ? PowerSource::kRapl : PowerSource::kCpuModel;
    sample.joules_delta = total - last_total_;
    sample.joules_total = total;
    sample.watts = dt > 0 ? sample.joules_delta / dt : 0;
    last_total_ = total;
    last_poll_ = now;
  }
  if (on_sample_) on_sample_(sample);
  return sample;
}

void PowerMonitor::AdvanceShareLocked(absl::Time now) {
  if (active_batches_ > 0 && now > share_updated_) {
    share_seconds_ += absl::ToDoubleSeconds(now - share_updated_) / active_batches_;
  }
  share_updated_ = std::max(share_updated_, now);
}

PowerMonitor::BatchToken PowerMonitor::BeginBatch() {
  absl::MutexLock lock(&mu_);
  const absl::Time now = options_.now();
  AdvanceShareLocked(now);
  ++active_batches_;
  return {now, share_seconds_, EnergyJoulesLocked(now)};
}

double PowerMonitor::EndBatch(const BatchToken& token) {
  absl::MutexLock lock(&mu_);
  const absl::Time now = options_.now();
  AdvanceShareLocked(now);
  active_batches_ = std::max(0, active_batches_ - 1);
  const double joules = EnergyJoulesLocked(now) - token.joules_start;
  const double wall = absl::ToDoubleSeconds(now - token.start);
  if (wall <= 0 || joules <= 0) return 0;
  const double share = share_seconds_ - token.share_start;
  return joules * std::clamp(share / wall, 0.0, 1.0);
}

void PowerMonitor::PollingThread() {
  absl::MutexLock lock(&stop_mu_);
  while (!stopping_) {
    // Wakes early only to stop.
    stop_mu_.AwaitWithTimeout(absl::Condition(&stopping_), options_.poll_interval);
    if (stopping_) break;
    stop_mu_.Unlock();
    Poll();
    stop_mu_.Lock();
  }
}

}  // namespace potamoi::server::power
