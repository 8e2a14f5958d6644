// The potamoi.v1.Grounding service on gRPC's callback API (the pattern of gRPC's
// examples/cpp route_guide_callback_server.cc): each RPC gets a heap-allocated reactor
// that hands work to the InferencePipeline and is finished by the pipeline's completion,
// so no gRPC thread ever waits for the model.
//
//   GroundingService service(options, &metrics, &clock);
//   builder.RegisterService(&service);      // before the model is loaded: answers
//   ...                                     // FAILED_PRECONDITION until SetPipeline
//   service.SetPipeline(pipeline.get(), backend.info());
//   ...
//   service.BeginShutdown(grace);           // streams finish after their pending frames
//
// Every RPC gets exactly one answer; every stream frame exactly one StreamResponse.
// Thread-safety: all public methods are thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <set>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "potamoi/v1/grounding.grpc.pb.h"
#include "server/batcher/clock.h"
#include "server/metrics/metrics.h"
#include "server/service/pipeline.h"
#include "server/service/proto_conversion.h"

namespace potamoi::server {

class StreamReactor;

struct ServiceOptions {
  InputLimits limits;
  std::string auth_token;                  // "" = no check
  uint32_t default_max_queued_frames = 8;  // StreamConfig.max_queued_frames = 0
  uint32_t max_queued_frames_limit = 64;   // larger requests are capped to this
};

// The service settings of a daemon configuration.
ServiceOptions ServiceOptionsFrom(const ServerConfig& config);

// GroundStream is registered raw (bytes in, bytes out) and its reactor parses each message
// itself: gRPC reports a message it cannot parse (a prompt that is not UTF-8, say) to a
// typed reactor exactly as it reports the client's half-close, so that frame went
// unanswered under an OK status. Every method of the service must be named here.
using GroundingServiceBase =
    v1::Grounding::WithCallbackMethod_Ground<v1::Grounding::WithRawCallbackMethod_GroundStream<
        v1::Grounding::WithCallbackMethod_GetModelInfo<v1::Grounding::Service>>>;

class GroundingService final : public GroundingServiceBase {
 public:
  GroundingService(const ServiceOptions& options, metrics::Metrics* metrics,
                   const batcher::Clock* clock);
  ~GroundingService() override;

  // Makes the service ready; `pipeline` must stay valid until the gRPC server has shut
  // down. Before this every RPC answers FAILED_PRECONDITION ("model not loaded").
  void SetPipeline(InferencePipeline* pipeline, const engine::ModelInfo& info);
  // Open streams stop taking frames (answered UNAVAILABLE) and finish once their pending
  // frames are answered. Unary calls already received run to completion. `grace` is the
  // drain's length (gRPC cuts the calls still open when it ends).
  void BeginShutdown(absl::Duration grace);

  grpc::ServerUnaryReactor* Ground(grpc::CallbackServerContext* context,
                                   const v1::GroundRequest* request,
                                   v1::GroundResponse* response) override;
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* GroundStream(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const v1::GetModelInfoRequest* request,
                                         v1::ModelInfo* response) override;

  // --- for the reactors
  // Unauthenticated unless the call carries "authorization: Bearer <token>" (when a
  // token is configured); FailedPrecondition before SetPipeline.
  absl::Status Admit(const grpc::CallbackServerContext& context) const;
  InferencePipeline* pipeline() const { return pipeline_.load(std::memory_order_acquire); }
  const ServiceOptions& options() const { return options_; }
  metrics::Metrics& metrics() { return *metrics_; }
  const batcher::Clock& clock() const { return *clock_; }
  const std::string& model_version() const { return model_version_; }
  bool shutting_down() const { return shutting_down_.load(); }
  // The drain's grace period has run out at `now`: gRPC is cutting the calls still open.
  bool drain_over(absl::Time now) const;
  std::string NextRequestId(const char* prefix);
  // Registered streams hear BeginShutdown. Register returns false once shutting down.
  bool RegisterStream(StreamReactor* stream);
  void UnregisterStream(StreamReactor* stream);

 private:
  const ServiceOptions options_;
  metrics::Metrics* const metrics_;
  const batcher::Clock* const clock_;
  std::atomic<InferencePipeline*> pipeline_{nullptr};
  engine::ModelInfo info_;     // written once before pipeline_ is published
  std::string model_version_;  // likewise
  std::atomic<bool> shutting_down_{false};
  std::atomic<int64_t> drain_end_us_{INT64_MAX};  // on clock_, as Unix microseconds
  std::atomic<uint64_t> next_request_{1};
  absl::Mutex streams_mu_;
  std::set<StreamReactor*> streams_ ABSL_GUARDED_BY(streams_mu_);
};

// gRPC deadline -> the time on `clock` (InfiniteFuture when the client set none): the time
// left now, added to clock.Now(), so a later step of the wall clock does not move it. Taken
// once, when the call arrives.
absl::Time DeadlineOf(const grpc::CallbackServerContext& context, const batcher::Clock& clock);

// The status a call (its arrival and DeadlineOf on the service's clock) cancelled at `now`
// ends with: UNAVAILABLE once the drain is over (gRPC cancels the calls still open when
// the grace period ends), DEADLINE_EXCEEDED when the cancel is the client's deadline
// timer (it fires a little before ours), else CANCELLED with `cancelled_message`. During
// the drain a deadline or a client's cancel is still just that.
absl::Status CancelStatus(absl::Time arrival, absl::Time deadline, absl::Time now,
                          absl::string_view cancelled_message, bool drain_over);

}  // namespace potamoi::server
