// potamoi-server: the daemon's lifecycle, in order (after Triton server's src/main.cc):
// parse the configuration, start metrics and power sensing, open the gRPC endpoint
// (health NOT_SERVING), load and warm up the model, start the pipeline and report
// SERVING, wait for SIGTERM/SIGINT, then drain: NOT_SERVING, streams wind down, the
// server stops accepting and gives in-flight RPCs the grace period, the pipeline stops,
// exit 0. Which model runs is decided at link time (server/service/backend.h).
#include <pthread.h>
#include <signal.h>

#include <cstdlib>
#include <memory>
#include <thread>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "server/batcher/clock.h"
#include "server/config/logging.h"
#include "server/config/server_config.h"
#include "server/metrics/exposer.h"
#include "server/metrics/metrics.h"
#include "server/power/power_monitor.h"
#include "server/power/process_stats.h"
#include "server/service/backend.h"
#include "server/service/grpc_server.h"
#include "server/service/inference_service.h"
#include "server/service/pipeline.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

// Blocks SIGTERM/SIGINT in this and every later thread and waits for them on one
// thread of their own, so no handler runs at an arbitrary point. The first starts the
// drain; a second (an operator's repeated Ctrl-C) ends the process at once, as the
// signal's default action would, rather than staying pending through a long drain.
void WatchTerminationSignals(absl::Notification* stop) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread([set, stop] {
    int signal = 0;
    const auto name = [&] { return signal == SIGTERM ? "SIGTERM" : "SIGINT"; };
    if (sigwait(&set, &signal) != 0) return;
    spdlog::info("received {}; shutting down (again to exit without the drain)", name());
    stop->Notify();
    if (sigwait(&set, &signal) != 0) return;
    spdlog::warn("received {} during the drain; exiting now", name());
    spdlog::shutdown();
    std::_Exit(128 + signal);
  }).detach();
}

// Process CPU time and memory, refreshed at each scrape.
void AddProcessSampler(metrics::Metrics& m) {
  auto last_cpu = std::make_shared<double>(0.0);
  m.AddSampler([&m, last_cpu] {
    if (auto cpu = power::ProcessCpuSeconds(); cpu.ok() && *cpu > *last_cpu) {
      m.process_cpu_seconds().Increment(*cpu - *last_cpu);
      *last_cpu = *cpu;
    }
    if (auto rss = power::ResidentMemoryBytes(); rss.ok()) {
      m.process_resident_memory().Set(static_cast<double>(*rss));
    }
  });
}

absl::StatusOr<std::unique_ptr<power::PowerMonitor>> StartPower(const ServerConfig& c,
                                                                metrics::Metrics& m,
                                                                const batcher::Clock& clock) {
  power::PowerOptions o;
  o.now = [&clock] { return clock.Now(); };
  o.mode = c.power_source;
  o.sysfs_root = c.power_sysfs_root;
  o.watts_per_busy_core = c.power_watts_per_core;
  o.idle_watts = c.power_idle_watts;
  o.poll_interval = absl::Milliseconds(c.power_poll_ms);
  return power::PowerMonitor::Create(
      o, [&m](const power::PowerSample& s) { RecordPowerSample(m, s); });
}

void PublishModel(metrics::Metrics& m, const engine::ModelInfo& info) {
  m.model_macs_per_sample().Set(static_cast<double>(info.macs_per_sample));
  m.model_parameters().Set(static_cast<double>(info.parameters));
  m.ModelInfo(info.name, info.version).Set(1);
  m.model_ready().Set(1);
}

int RunServer(const ServerConfig& config) {
  absl::Notification stop;
  WatchTerminationSignals(&stop);
  spdlog::info("potamoi-server starting: {}", Describe(config));

  // Metrics first, so start-up itself is observable.
  auto metrics = std::make_shared<metrics::Metrics>();
  AddProcessSampler(*metrics);
  std::unique_ptr<metrics::Exposer> exposer;
  if (!config.metrics_listen.empty()) {
    auto e = metrics::Exposer::Create(config.metrics_listen);
    if (!e.ok()) {
      spdlog::critical("{}", std::string(e.status().message()));
      return 1;
    }
    exposer = std::move(*e);
    exposer->RegisterCollectable(metrics);
    spdlog::info("metrics listening on port {} (/metrics)", exposer->GetListeningPorts().at(0));
  }
  // One monotonic clock for the power integration, the batcher and the deadlines.
  batcher::MonotonicClock clock;
  auto power = StartPower(config, *metrics, clock);
  if (!power.ok()) {
    spdlog::critical("power: {}", std::string(power.status().message()));
    return 1;
  }

  // The endpoint answers health checks (NOT_SERVING) while the model loads.
  GroundingService service(ServiceOptionsFrom(config), metrics.get(), &clock);
  auto grpc = StartGrpcServer(config, {&service});
  if (!grpc.ok()) {
    spdlog::critical("{}", std::string(grpc.status().message()));
    return 1;
  }
  spdlog::info("grpc listening on port {}", grpc->port);

  absl::StatusOr<std::unique_ptr<InferenceBackend>> backend = CreateBackend(config);
  absl::Status ready = backend.status();
  // A SIGTERM during a long load is honoured when the load returns: no warm-up, and health
  // never says SERVING (an orchestrator would otherwise SIGKILL us after its grace).
  if (ready.ok() && config.warmup && !stop.HasBeenNotified()) ready = (*backend)->Warmup();
  std::unique_ptr<InferencePipeline> pipeline;
  if (ready.ok()) {
    auto p = InferencePipeline::Create(backend->get(), PipelineOptionsFrom(config), metrics.get(),
                                       power->get(), &clock);
    ready = p.status();
    if (p.ok()) pipeline = std::move(*p);
  }
  if (!ready.ok()) {
    spdlog::critical("model '{}': {}", config.model_path, ready.ToString());
    grpc->server->Shutdown(std::chrono::system_clock::now());
    return 1;
  }
  if (stop.HasBeenNotified()) {
    spdlog::info("stop requested while loading the model; shutting down");
  } else {
    const engine::ModelInfo& info = (*backend)->info();
    service.SetPipeline(pipeline.get(), info);
    PublishModel(*metrics, info);
    SetServing(grpc->server.get(), true);
    spdlog::info("serving model {} {} ({} instance(s), max batch {})", info.name, info.version,
                 (*backend)->instances(), pipeline->max_batch_size());
    stop.WaitForNotification();
  }

  // Drain: refuse new work, let what was accepted finish within the grace period.
  SetServing(grpc->server.get(), false);
  metrics->model_ready().Set(0);
  const auto grace = std::chrono::milliseconds(config.shutdown_grace_ms);
  service.BeginShutdown(absl::FromChrono(grace));
  grpc->server->Shutdown(std::chrono::system_clock::now() + grace);
  grpc->server->Wait();
  pipeline->Stop();
  (*power)->Stop();
  exposer.reset();  // stop scrapes before what the samplers read goes away
  spdlog::info("shut down cleanly");
  return 0;
}

}  // namespace
}  // namespace potamoi::server

int main(int argc, char** argv) {
  using namespace potamoi::server;
  ParseResult parsed = ParseServerConfig(argc, argv, Environment());
  if (!parsed.config) return parsed.exit_code;
  if (absl::Status s = SetupLogging(parsed.config->log_format, parsed.config->log_level); !s.ok()) {
    spdlog::critical("{}", std::string(s.message()));
    return 2;
  }
  return RunServer(*parsed.config);
}
