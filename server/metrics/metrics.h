// Every metric the daemon exports, registered in one constructor (as Triton's
// src/metrics.cc does) and passed around as a Metrics& — no singleton. docs/metrics.md
// lists them all: name, type, labels, meaning.
//
//   auto metrics = std::make_shared<Metrics>();
//   metrics->Requests(Method::kGround, /*grpc code*/ 0).Increment();
//   metrics->request_duration(Method::kGround).Observe(seconds);
//   metrics->AddSampler([&] { metrics->queue_depth_batch().Set(batcher.queue_depth()); });
//   exposer->RegisterCollectable(metrics);   // Collect() runs the samplers first
//
// Hot-path accessors return references created up front (or cached after first use, for
// the method x status-code counters), so an observation is a few relaxed atomics and no
// lock. Thread-safety: all methods are thread-safe; samplers run on the scraping thread,
// one scrape at a time.
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/metrics/registry.h"

namespace potamoi::server::metrics {

enum class Method { kGround, kGroundStream, kGetModelInfo };
inline constexpr int kNumMethods = 3;
inline constexpr int kNumStatusCodes = 17;  // google.rpc.Code 0..16

const char* MethodName(Method m);
// "OK", "CANCELLED", ..., "UNAUTHENTICATED" (gRPC's names); "UNKNOWN" out of range.
const char* StatusCodeName(int code);

// Histogram buckets (seconds) shared by every latency histogram.
const Histogram::BucketBoundaries& LatencyBuckets();

class Metrics final : public Collectable {
 public:
  Metrics();

  // Runs every sampler (in registration order), then collects the registry.
  std::vector<MetricFamily> Collect() const override;
  // `sampler` refreshes sampled values (queue depth, process stats, power) just before
  // each scrape. It must not call Collect(). Returns a handle for RemoveSampler, which
  // the owner of whatever the sampler reads calls before that goes away.
  int AddSampler(std::function<void()> sampler);
  void RemoveSampler(int handle);
  Registry& registry() { return *registry_; }

  // --- requests
  Counter& Requests(Method method, int status_code);
  Gauge& in_flight(Method m) { return *in_flight_[static_cast<int>(m)]; }
  Histogram& request_duration(Method m) { return *request_duration_[static_cast<int>(m)]; }
  Counter& StreamFrames(int status_code);
  Counter& stream_frames_dropped_superseded() { return *frames_dropped_superseded_; }
  Counter& stream_frames_dropped_queue_full() { return *frames_dropped_queue_full_; }

  // --- pipeline stages
  Histogram& queue_duration() { return *queue_duration_; }
  Histogram& preprocess_duration() { return *preprocess_duration_; }
  Histogram& inference_duration() { return *inference_duration_; }
  Histogram& postprocess_duration() { return *postprocess_duration_; }
  Gauge& queue_depth_preprocess() { return *queue_depth_preprocess_; }
  Gauge& queue_depth_batch() { return *queue_depth_batch_; }

  // --- batching
  Histogram& batch_size() { return *batch_size_; }
  // "full", "delay" or "deadline" (batcher::Name(CloseReason)).
  Counter& batches_closed_full() { return *batches_full_; }
  Counter& batches_closed_delay() { return *batches_delay_; }
  Counter& batches_closed_deadline() { return *batches_deadline_; }
  Gauge& batch_latency_estimate() { return *batch_latency_estimate_; }

  // --- model
  Counter& prompt_cache_hits() { return *prompt_cache_hits_; }
  Counter& prompt_cache_misses() { return *prompt_cache_misses_; }
  Counter& radar_check_lowered() { return *radar_check_lowered_; }
  Counter& position_check_lowered() { return *position_check_lowered_; }
  Counter& color_check_lowered() { return *color_check_lowered_; }
  Counter& count_check_lowered() { return *count_check_lowered_; }
  Gauge& model_macs_per_sample() { return *model_macs_per_sample_; }
  Gauge& model_parameters() { return *model_parameters_; }
  Gauge& ModelInfo(const std::string& name, const std::string& version);
  Gauge& model_ready() { return *model_ready_; }

  // --- power and process
  // The power of the source in use ("rapl" | "cpu_model"). A source given up (RAPL after
  // its reads failed) loses its series rather than repeating its last reading.
  void SetPowerWatts(const std::string& source, double watts);
  Counter& EnergyJoules(const std::string& source);
  Histogram& inference_energy() { return *inference_energy_; }
  Counter& process_cpu_seconds() { return *process_cpu_seconds_; }
  Gauge& process_resident_memory() { return *process_resident_memory_; }

 private:
  std::shared_ptr<Registry> registry_;
  Family<Counter>* requests_family_;
  Family<Counter>* frames_family_;
  Family<Gauge>* model_info_family_;
  Family<Gauge>* power_family_;
  Family<Counter>* energy_family_;
  absl::Mutex power_mu_;
  Gauge* power_in_use_ ABSL_GUARDED_BY(power_mu_) = nullptr;
  // Lazily created per (method, code): lock-free after the first use of each pair.
  mutable std::array<std::atomic<Counter*>, kNumMethods * kNumStatusCodes> requests_{};
  mutable std::array<std::atomic<Counter*>, kNumStatusCodes> frames_{};
  std::array<Gauge*, kNumMethods> in_flight_{};
  std::array<Histogram*, kNumMethods> request_duration_{};
  Counter* frames_dropped_superseded_;
  Counter* frames_dropped_queue_full_;
  Histogram* queue_duration_;
  Histogram* preprocess_duration_;
  Histogram* inference_duration_;
  Histogram* postprocess_duration_;
  Gauge* queue_depth_preprocess_;
  Gauge* queue_depth_batch_;
  Histogram* batch_size_;
  Counter* batches_full_;
  Counter* batches_delay_;
  Counter* batches_deadline_;
  Gauge* batch_latency_estimate_;
  Counter* prompt_cache_hits_;
  Counter* prompt_cache_misses_;
  Counter* radar_check_lowered_;
  Counter* position_check_lowered_;
  Counter* color_check_lowered_;
  Counter* count_check_lowered_;
  Gauge* model_macs_per_sample_;
  Gauge* model_parameters_;
  Gauge* model_ready_;
  Histogram* inference_energy_;
  Counter* process_cpu_seconds_;
  Gauge* process_resident_memory_;

  mutable absl::Mutex samplers_mu_;
  std::vector<std::pair<int, std::function<void()>>> samplers_ ABSL_GUARDED_BY(samplers_mu_);
  int next_sampler_ ABSL_GUARDED_BY(samplers_mu_) = 0;
};

}  // namespace potamoi::server::metrics
