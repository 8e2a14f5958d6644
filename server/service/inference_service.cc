#include "server/service/inference_service.h"

#include <chrono>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "server/service/status_conversion.h"
#include "server/service/stream_reactor.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

using metrics::Method;

// A client's deadline travels as a relative timeout (grpc-timeout), so the server's copy
// starts when the headers arrive, a little after the client's, and is rounded up to the
// encoding's unit (10 ms for 1-10 s, 100 ms for 10-100 s: under 1 % of the timeout). When
// the client's own timer fires first, its cancel reaches us just before our deadline
// (0.3-0.5 ms early for a 150 ms deadline on a loaded loopback; a 3 s deadline arrived
// 7.8 ms longer): a cancel within 20 ms + 1 % of the call's budget of the deadline is
// counted as that deadline.
constexpr absl::Duration kDeadlineSkew = absl::Milliseconds(20);

// Constant-time comparison, so the token cannot be guessed byte by byte from timings.
bool SecureEquals(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// One Ground call. Deleted when the three owners are through with it: the handler that
// started it, the pipeline job (or the immediate refusal), and gRPC's OnDone.
class GroundReactor final : public grpc::ServerUnaryReactor {
 public:
  GroundReactor(GroundingService* service, grpc::CallbackServerContext* context,
                const v1::GroundRequest* request, v1::GroundResponse* response)
      : service_(service),
        context_(context),
        request_(request),
        response_(response),
        arrival_(service->clock().Now()),
        deadline_(DeadlineOf(*context, service->clock())) {}

  void Start() {
    service_->metrics().in_flight(Method::kGround).Increment();
    // A malformed id is refused in Submit; until then the log gets a server-made one.
    request_id_ =
        request_->request_id().empty() || !CheckClientId(request_->request_id(), "request_id").ok()
            ? service_->NextRequestId("g")
            : request_->request_id();
    if (absl::Status s = Submit(); !s.ok()) Complete(s);
    Unref();
  }

  void OnCancel() override {
    std::shared_ptr<JobControl> control;
    const absl::Time now = service_->clock().Now();
    absl::Status status = CancelStatus(arrival_, deadline_, now, "cancelled by the client",
                                       service_->drain_over(now));
    {
      absl::MutexLock lock(&mu_);
      cancelled_ = status;
      control = control_;
    }
    if (control != nullptr) control->Cancel(status);  // else Submit cancels it once stored
  }

  void OnDone() override { Unref(); }

 private:
  absl::Status Submit() {
    if (absl::Status s = service_->Admit(*context_); !s.ok()) return s;
    if (absl::Status s = CheckClientId(request_->request_id(), "request_id"); !s.ok()) return s;
    InferencePipeline* pipeline = service_->pipeline();
    if (absl::Status s =
            ToEngineInput(request_->image(), request_->radar(), request_->calibration(),
                          request_->prompt(), service_->options().limits, &input_);
        !s.ok())
      return s;
    absl::StatusOr<engine::RunOptions> run_options = ToRunOptions(request_->options());
    if (!run_options.ok()) return run_options.status();
    input_.input.map_colors = run_options->color_check;

    JobSpec spec;
    spec.priority = batcher::Priority::kBulk;
    spec.deadline = deadline_;
    spec.request_id = request_id_;
    spec.run_options = *run_options;
    spec.prepare = [this, pipeline] { return pipeline->backend().Prepare(input_.input); };
    spec.done = [this](absl::StatusOr<JobResult> result) { Complete(std::move(result)); };
    std::shared_ptr<JobControl> control = pipeline->Submit(std::move(spec));
    std::optional<absl::Status> cancelled;
    {
      absl::MutexLock lock(&mu_);
      control_ = control;
      cancelled = cancelled_;
    }
    if (cancelled.has_value()) control->Cancel(*cancelled);  // OnCancel came before control_
    return absl::OkStatus();
  }

  // The single place this call is answered.
  void Complete(absl::StatusOr<JobResult> result) {
    const absl::Time now = service_->clock().Now();
    const double total_ms = absl::ToDoubleMilliseconds(now - arrival_);
    absl::Status status = result.status();
    {
      // A job already running when the client cancelled still finishes, but the client
      // got the cancellation, and that is what is counted. gRPC's OnCancel runs on its
      // executor, after the cut itself (a busy machine delays it): a call gRPC has marked
      // cancelled, or one answered after the drain (all of whose calls gRPC cuts), is a
      // cancelled one already.
      absl::MutexLock lock(&mu_);
      const bool drain_over = service_->drain_over(now);
      if (!cancelled_.has_value() && (drain_over || context_->IsCancelled())) {
        cancelled_ = CancelStatus(arrival_, deadline_, now, "cancelled by the client", drain_over);
      }
      if (cancelled_.has_value()) status = *cancelled_;
    }
    if (status.ok()) {  // a cancelled call's response is never sent: no masks to encode
      ResponseTimings t{
          result->queue_ms, result->preprocess_ms, result->inference_ms, result->postprocess_ms,
          total_ms,         result->batch_size};
      status = FillResponse(result->output, t, result->energy_joules, service_->model_version(),
                            request_id_, response_);
    }
    const int code = static_cast<int>(status.code());
    metrics::Metrics& m = service_->metrics();
    m.Requests(Method::kGround, code).Increment();
    m.request_duration(Method::kGround).Observe(total_ms * 1e-3);
    m.in_flight(Method::kGround).Decrement();
    if (status.ok()) {
      spdlog::debug("rid={} Ground OK in {:.1f} ms (batch of {})", request_id_, total_ms,
                    result->batch_size);
    } else if (status.code() == absl::StatusCode::kInternal ||
               status.code() == absl::StatusCode::kUnknown) {
      spdlog::error("rid={} Ground failed: {}", request_id_, status.ToString());
    } else {
      spdlog::debug("rid={} Ground {}", request_id_, status.ToString());
    }
    Finish(ToGrpcStatus(status));
    Unref();
  }

  void Unref() {
    bool last = false;
    {
      absl::MutexLock lock(&mu_);
      last = --refs_ == 0;
    }
    if (last) delete this;
  }

  GroundingService* const service_;
  grpc::CallbackServerContext* const context_;
  const v1::GroundRequest* const request_;
  v1::GroundResponse* const response_;
  const absl::Time arrival_;
  const absl::Time deadline_;  // on the service's clock
  std::string request_id_;
  EngineInput input_;
  absl::Mutex mu_;
  int refs_ ABSL_GUARDED_BY(mu_) = 3;  // Start, the completion, OnDone
  std::shared_ptr<JobControl> control_ ABSL_GUARDED_BY(mu_);
  std::optional<absl::Status> cancelled_ ABSL_GUARDED_BY(mu_);  // set by OnCancel
};

}  // namespace

absl::Status CancelStatus(absl::Time arrival, absl::Time deadline, absl::Time now,
                          absl::string_view cancelled_message, bool drain_over) {
  if (drain_over) {
    return absl::UnavailableError(
        "server shutting down: the call outlasted the drain (--shutdown-grace-ms); retry "
        "on another server");
  }
  const bool expired = deadline != absl::InfiniteFuture() &&
                       now + kDeadlineSkew + (deadline - arrival) / 100 >= deadline;
  return expired ? absl::DeadlineExceededError("deadline exceeded")
                 : absl::CancelledError(cancelled_message);
}

absl::Time DeadlineOf(const grpc::CallbackServerContext& context, const batcher::Clock& clock) {
  const auto deadline = context.deadline();
  if (deadline >= std::chrono::system_clock::time_point::max() - std::chrono::hours(24 * 365)) {
    return absl::InfiniteFuture();
  }
  return clock.Now() + (absl::FromChrono(deadline) - absl::Now());
}

ServiceOptions ServiceOptionsFrom(const ServerConfig& c) {
  ServiceOptions o;
  o.limits.max_image_pixels = c.max_image_pixels;
  o.limits.max_prompt_chars = static_cast<size_t>(c.max_prompt_chars);
  o.limits.max_radar_points = static_cast<size_t>(c.max_radar_points);
  o.auth_token = c.auth_token;
  o.max_queued_frames_limit = static_cast<uint32_t>(c.stream_max_queued_frames);
  o.default_max_queued_frames = std::min<uint32_t>(8, o.max_queued_frames_limit);
  return o;
}

GroundingService::GroundingService(const ServiceOptions& options, metrics::Metrics* metrics,
                                   const batcher::Clock* clock)
    : options_(options), metrics_(metrics), clock_(clock) {}

GroundingService::~GroundingService() = default;

void GroundingService::SetPipeline(InferencePipeline* pipeline, const engine::ModelInfo& info) {
  info_ = info;
  model_version_ = info.version;
  pipeline_.store(pipeline, std::memory_order_release);
}

void GroundingService::BeginShutdown(absl::Duration grace) {
  drain_end_us_.store(absl::ToUnixMicros(clock_->Now() + grace));
  shutting_down_.store(true);
  absl::MutexLock lock(&streams_mu_);
  for (StreamReactor* s : streams_) s->BeginShutdown();
}

bool GroundingService::drain_over(absl::Time now) const {
  // A little early: gRPC's cut, timed from its own clock read just after ours, must not
  // be taken for the client's cancel.
  return shutting_down_.load() &&
         now + absl::Milliseconds(5) >= absl::FromUnixMicros(drain_end_us_.load());
}

absl::Status GroundingService::Admit(const grpc::CallbackServerContext& context) const {
  if (!options_.auth_token.empty()) {
    const auto& md = context.client_metadata();
    auto it = md.find("authorization");
    const std::string expected = "Bearer " + options_.auth_token;
    if (it == md.end() ||
        !SecureEquals(std::string_view(it->second.data(), it->second.size()), expected)) {
      return absl::UnauthenticatedError(
          "missing or wrong bearer token (metadata 'authorization: Bearer <token>')");
    }
  }
  if (pipeline() == nullptr) {
    return absl::FailedPreconditionError("model not loaded yet: wait for health SERVING");
  }
  return absl::OkStatus();
}

std::string GroundingService::NextRequestId(const char* prefix) {
  return absl::StrCat(prefix, "-", next_request_.fetch_add(1));
}

bool GroundingService::RegisterStream(StreamReactor* stream) {
  absl::MutexLock lock(&streams_mu_);
  if (shutting_down_.load()) return false;
  streams_.insert(stream);
  return true;
}

void GroundingService::UnregisterStream(StreamReactor* stream) {
  absl::MutexLock lock(&streams_mu_);
  streams_.erase(stream);
}

grpc::ServerUnaryReactor* GroundingService::Ground(grpc::CallbackServerContext* context,
                                                   const v1::GroundRequest* request,
                                                   v1::GroundResponse* response) {
  auto* reactor = new GroundReactor(this, context, request, response);
  reactor->Start();
  return reactor;
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* GroundingService::GroundStream(
    grpc::CallbackServerContext* context) {
  auto* reactor = new StreamReactor(this, context);
  reactor->Start();
  return reactor;
}

grpc::ServerUnaryReactor* GroundingService::GetModelInfo(grpc::CallbackServerContext* context,
                                                         const v1::GetModelInfoRequest*,
                                                         v1::ModelInfo* response) {
  const absl::Time start = clock_->Now();
  absl::Status status = Admit(*context);
  if (status.ok()) FillModelInfo(info_, pipeline()->max_batch_size(), response);
  metrics_->Requests(metrics::Method::kGetModelInfo, static_cast<int>(status.code())).Increment();
  metrics_->request_duration(metrics::Method::kGetModelInfo)
      .Observe(absl::ToDoubleSeconds(clock_->Now() - start));
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

}  // namespace potamoi::server
