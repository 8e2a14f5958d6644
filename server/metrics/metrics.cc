#include "server/metrics/metrics.h"

namespace potamoi::server::metrics {
namespace {

constexpr const char* kStatusNames[kNumStatusCodes] = {
    "OK",        "CANCELLED",      "UNKNOWN",           "INVALID_ARGUMENT",   "DEADLINE_EXCEEDED",
    "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION",
    "ABORTED",   "OUT_OF_RANGE",   "UNIMPLEMENTED",     "INTERNAL",           "UNAVAILABLE",
    "DATA_LOSS", "UNAUTHENTICATED"};

Histogram* NewHistogram(Registry& r, const char* name, const char* help,
                        const Histogram::BucketBoundaries& buckets, const Labels& labels = {}) {
  return &BuildHistogram().Name(name).Help(help).Register(r).Add(labels, buckets);
}
Counter* NewCounter(Registry& r, const char* name, const char* help, const Labels& labels = {}) {
  return &BuildCounter().Name(name).Help(help).Register(r).Add(labels);
}
Gauge* NewGauge(Registry& r, const char* name, const char* help, const Labels& labels = {}) {
  return &BuildGauge().Name(name).Help(help).Register(r).Add(labels);
}

}  // namespace

const char* MethodName(Method m) {
  switch (m) {
    case Method::kGround:
      return "Ground";
    case Method::kGroundStream:
      return "GroundStream";
    case Method::kGetModelInfo:
      return "GetModelInfo";
  }
  return "unknown";
}

const char* StatusCodeName(int code) {
  return code >= 0 && code < kNumStatusCodes ? kStatusNames[code] : "UNKNOWN";
}

const Histogram::BucketBoundaries& LatencyBuckets() {
  static const Histogram::BucketBoundaries buckets = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30};
  return buckets;
}

Metrics::Metrics() : registry_(std::make_shared<Registry>()) {
  Registry& r = *registry_;
  const auto& lat = LatencyBuckets();

  requests_family_ = &BuildCounter()
                          .Name("potamoi_requests_total")
                          .Help("RPCs answered, by method and gRPC status code.")
                          .Register(r);
  auto& in_flight = BuildGauge()
                        .Name("potamoi_requests_in_flight")
                        .Help("RPCs received and not yet answered.")
                        .Register(r);
  auto& duration = BuildHistogram()
                       .Name("potamoi_request_duration_seconds")
                       .Help(
                           "End-to-end RPC latency, arrival to answer (per stream frame for "
                           "GroundStream).")
                       .Register(r);
  for (int m = 0; m < kNumMethods; ++m) {
    const Labels labels{{"method", MethodName(static_cast<Method>(m))}};
    in_flight_[m] = &in_flight.Add(labels);
    request_duration_[m] = &duration.Add(labels, lat);
  }
  frames_family_ = &BuildCounter()
                        .Name("potamoi_stream_frames_total")
                        .Help("Stream frames answered, by the status in their own answer.")
                        .Register(r);
  auto& dropped = BuildCounter()
                      .Name("potamoi_stream_frames_dropped_total")
                      .Help(
                          "Stream frames not run: superseded (DROP_POLICY_LATEST_ONLY) or "
                          "queue_full (DROP_POLICY_QUEUE bound reached).")
                      .Register(r);
  frames_dropped_superseded_ = &dropped.Add({{"reason", "superseded"}});
  frames_dropped_queue_full_ = &dropped.Add({{"reason", "queue_full"}});

  queue_duration_ = NewHistogram(
      r, "potamoi_queue_duration_seconds",
      "Time waiting for a preprocessing worker, then in the batch queue until the batch starts.",
      lat);
  preprocess_duration_ = NewHistogram(r, "potamoi_preprocess_duration_seconds",
                                      "Decode, resize, radar projection and tokenisation, per "
                                      "request.",
                                      lat);
  inference_duration_ = NewHistogram(r, "potamoi_inference_duration_seconds",
                                     "Network execution time, per batch.", lat);
  postprocess_duration_ = NewHistogram(r, "potamoi_postprocess_duration_seconds",
                                       "Box decoding, NMS, masks and RLE, per request.", lat);
  auto& depth = BuildGauge()
                    .Name("potamoi_queue_depth")
                    .Help("Requests waiting, by stage: preprocess (worker pool) or batch.")
                    .Register(r);
  queue_depth_preprocess_ = &depth.Add({{"stage", "preprocess"}});
  queue_depth_batch_ = &depth.Add({{"stage", "batch"}});

  batch_size_ = NewHistogram(r, "potamoi_batch_size", "Requests per executed batch.",
                             {1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64});
  auto& batches = BuildCounter()
                      .Name("potamoi_batches_total")
                      .Help(
                          "Batches executed, by why the batcher closed them: full, delay "
                          "(max queue delay reached) or deadline (a request would miss it).")
                      .Register(r);
  batches_full_ = &batches.Add({{"reason", "full"}});
  batches_delay_ = &batches.Add({{"reason", "delay"}});
  batches_deadline_ = &batches.Add({{"reason", "deadline"}});
  batch_latency_estimate_ = NewGauge(r, "potamoi_batch_latency_estimate_seconds",
                                     "Moving average of batch execution time, used to shed "
                                     "requests that cannot meet their deadline.");

  prompt_cache_hits_ = NewCounter(r, "potamoi_prompt_cache_hits_total",
                                  "Prompt encodings served from the engine's cache.");
  prompt_cache_misses_ = NewCounter(r, "potamoi_prompt_cache_misses_total",
                                    "Prompt encodings computed (cache misses).");
  radar_check_lowered_ = NewCounter(r, "potamoi_radar_check_lowered_targets_total",
                                    "Targets whose score the radar check lowered: their "
                                    "range or motion contradicted the prompt (or they stood "
                                    "still where it asks for a speed), or they fell outside "
                                    "its nearest / farthest / fastest order.");
  position_check_lowered_ = NewCounter(r, "potamoi_position_check_lowered_targets_total",
                                       "Targets whose score the position check lowered: their "
                                       "box lay outside the third of the frame the prompt "
                                       "named, or outside its leftmost / rightmost order.");
  color_check_lowered_ = NewCounter(r, "potamoi_color_check_lowered_targets_total",
                                    "Targets whose score the colour check lowered: their "
                                    "box held clearly less of the colour the prompt named "
                                    "than the best candidates'.");
  count_check_lowered_ = NewCounter(r, "potamoi_count_check_lowered_targets_total",
                                    "Targets whose score the count check lowered: the prompt "
                                    "named k targets and they were not among the k best.");
  model_macs_per_sample_ = NewGauge(r, "potamoi_model_macs_per_sample",
                                    "Multiply-accumulates per sample of the loaded model.");
  model_parameters_ = NewGauge(r, "potamoi_model_parameters", "Parameters of the loaded model.");
  model_info_family_ = &BuildGauge()
                            .Name("potamoi_model_info")
                            .Help("1 for the loaded model, labelled with its name and version.")
                            .Register(r);
  model_ready_ = NewGauge(r, "potamoi_model_ready",
                          "1 once the model is loaded and warmed up (health SERVING).");

  power_family_ = &BuildGauge()
                       .Name("potamoi_power_watts")
                       .Help(
                           "Estimated power over the last poll interval, by source: rapl "
                           "(powercap energy counters) or cpu_model (CPU time x watts per "
                           "busy core + idle watts).")
                       .Register(r);
  energy_family_ = &BuildCounter()
                        .Name("potamoi_energy_joules_total")
                        .Help(
                            "Estimated energy since start, by source (see "
                            "potamoi_power_watts).")
                        .Register(r);
  inference_energy_ = NewHistogram(
      r, "potamoi_inference_energy_joules", "Estimated energy per request: its share of its batch.",
      {0.001, 0.005, 0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 25, 100});
  process_cpu_seconds_ =
      NewCounter(r, "potamoi_process_cpu_seconds_total", "User and system CPU time of the daemon.");
  process_resident_memory_ =
      NewGauge(r, "potamoi_process_resident_memory_bytes", "Resident set size of the daemon.");
}

std::vector<MetricFamily> Metrics::Collect() const {
  {
    absl::MutexLock lock(&samplers_mu_);
    for (const auto& [handle, sampler] : samplers_) sampler();
  }
  return registry_->Collect();
}

int Metrics::AddSampler(std::function<void()> sampler) {
  absl::MutexLock lock(&samplers_mu_);
  samplers_.emplace_back(next_sampler_, std::move(sampler));
  return next_sampler_++;
}

void Metrics::RemoveSampler(int handle) {
  absl::MutexLock lock(&samplers_mu_);
  std::erase_if(samplers_, [handle](const auto& s) { return s.first == handle; });
}

Counter& Metrics::Requests(Method method, int status_code) {
  if (status_code < 0 || status_code >= kNumStatusCodes) status_code = 2;  // UNKNOWN
  auto& slot = requests_[static_cast<int>(method) * kNumStatusCodes + status_code];
  Counter* c = slot.load(std::memory_order_acquire);
  if (c == nullptr) {
    // Family::Add returns the same member for the same labels, so a race is harmless.
    c = &requests_family_->Add(
        {{"method", MethodName(method)}, {"code", StatusCodeName(status_code)}});
    slot.store(c, std::memory_order_release);
  }
  return *c;
}

Counter& Metrics::StreamFrames(int status_code) {
  if (status_code < 0 || status_code >= kNumStatusCodes) status_code = 2;
  auto& slot = frames_[status_code];
  Counter* c = slot.load(std::memory_order_acquire);
  if (c == nullptr) {
    c = &frames_family_->Add({{"code", StatusCodeName(status_code)}});
    slot.store(c, std::memory_order_release);
  }
  return *c;
}

Gauge& Metrics::ModelInfo(const std::string& name, const std::string& version) {
  return model_info_family_->Add({{"name", name}, {"version", version}});
}

void Metrics::SetPowerWatts(const std::string& source, double watts) {
  absl::MutexLock lock(&power_mu_);
  Gauge& gauge = power_family_->Add({{"source", source}});
  gauge.Set(watts);
  if (power_in_use_ != nullptr && power_in_use_ != &gauge) power_family_->Remove(power_in_use_);
  power_in_use_ = &gauge;
}

Counter& Metrics::EnergyJoules(const std::string& source) {
  return energy_family_->Add({{"source", source}});
}

}  // namespace potamoi::server::metrics
