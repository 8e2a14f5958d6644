#include "server/service/stream_reactor.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "server/service/inference_service.h"
#include "server/service/status_conversion.h"
#include "spdlog/spdlog.h"

namespace potamoi::server {
namespace {

using metrics::Method;

}  // namespace

StreamReactor::StreamReactor(GroundingService* service, grpc::CallbackServerContext* context)
    : service_(service),
      context_(context),
      arrival_(service->clock().Now()),
      deadline_(DeadlineOf(*context, service->clock())) {}

StreamReactor::~StreamReactor() = default;

void StreamReactor::Start() {
  service_->metrics().in_flight(Method::kGroundStream).Increment();
  Actions actions;
  absl::Status admitted = service_->Admit(*context_);
  if (admitted.ok() && !service_->RegisterStream(this)) {
    admitted = absl::UnavailableError("server is shutting down");
  }
  registered_ = admitted.ok();
  {
    // Under mu_: once registered, BeginShutdown may Finish the call at any moment, and a
    // read must not start after that.
    absl::MutexLock lock(&mu_);
    if (!admitted.ok()) {
      FinishLocked(actions, admitted);
    } else if (!finished_) {
      StartRead(&incoming_bytes_);
    }
  }
  Run(actions);
  Unref();
}

void StreamReactor::OnReadDone(bool ok) {
  if (!ok) {  // the client half-closed, or the call is over
    Actions actions;
    {
      absl::MutexLock lock(&mu_);
      read_done_ = true;
      if (!configured_ && end_status_.ok()) {
        end_status_ = absl::InvalidArgumentError(
            "GroundStream: the stream ended before its first message (`config`)");
      }
      PumpLocked(actions);
    }
    Run(actions);
    return;
  }
  if (!grpc::SerializationTraits<v1::StreamRequest>::Deserialize(&incoming_bytes_, &incoming_)
           .ok()) {
    EndReadsWithError(absl::InvalidArgumentError(
        "GroundStream: a message does not parse as a StreamRequest (is every string in it, "
        "the prompt and stream_id, valid UTF-8?)"));
    return;
  }
  bool configured = false;
  {
    absl::MutexLock lock(&mu_);
    configured = configured_;
  }
  if (!configured) {
    if (!incoming_.has_config()) {
      Actions actions;
      {
        absl::MutexLock lock(&mu_);
        FinishLocked(actions, absl::InvalidArgumentError(
                                  "GroundStream: the first message must carry `config`"));
      }
      Run(actions);
      return;
    }
    HandleConfig(incoming_.config());
  } else if (incoming_.has_frame()) {
    auto frame = std::make_unique<v1::Frame>();
    frame->Swap(incoming_.mutable_frame());
    HandleFrame(std::move(frame));
  } else {
    EndReadsWithError(absl::InvalidArgumentError(
        incoming_.has_config() ? "GroundStream: `config` is allowed only in the first message"
                               : "GroundStream: message carries neither config nor frame"));
    return;
  }
  incoming_.Clear();
  absl::MutexLock lock(&mu_);
  // Shutting down: no more reads, so a client that keeps sending cannot hold the call
  // open past the drain; the frames already read are answered, then UNAVAILABLE.
  if (finished_ || shutting_down_) return;
  if (slots_.size() >= kMaxPendingSlots) {
    read_paused_ = true;  // OnWriteDone resumes
  } else {
    StartRead(&incoming_bytes_);
  }
}

void StreamReactor::EndReadsWithError(absl::Status error) {
  // A protocol error ends the stream as a half-close does, with the error: frames already
  // accepted are still answered, then the call finishes (at once before the config).
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    read_done_ = true;
    end_status_ = std::move(error);
    PumpLocked(actions);
  }
  Run(actions);
}

absl::Status StreamReactor::CheckStreamPrompt(const std::string& prompt,
                                              const std::string& field) const {
  if (absl::Status s = CheckPrompt(prompt, field, service_->options().limits); !s.ok()) return s;
  // The model's own tokenizer too: a prompt it reads nothing of (only control characters,
  // say) must not become the stream's prompt and fail every frame after it.
  absl::Status readable = service_->pipeline()->backend().CheckPrompt(prompt);
  if (!readable.ok()) {
    return absl::Status(
        readable.code(),
        absl::StrCat(field, ": ", absl::StripPrefix(readable.message(), "prompt: ")));
  }
  return absl::OkStatus();
}

void StreamReactor::HandleConfig(const v1::StreamConfig& config) {
  Actions actions;
  absl::StatusOr<engine::RunOptions> run_options = ToRunOptions(config.options());
  absl::Status status = run_options.status();
  if (status.ok()) status = CheckCalibration(config.calibration(), "config.calibration");
  if (status.ok()) status = CheckClientId(config.stream_id(), "config.stream_id");
  // Empty: the frames carry the prompt.
  if (status.ok() && !config.prompt().empty()) {
    status = CheckStreamPrompt(config.prompt(), "config.prompt");
  }
  if (status.ok() && config.drop_policy() != v1::DROP_POLICY_UNSPECIFIED &&
      config.drop_policy() != v1::DROP_POLICY_LATEST_ONLY &&
      config.drop_policy() != v1::DROP_POLICY_QUEUE) {
    status = absl::InvalidArgumentError(
        absl::StrCat("config.drop_policy: unknown value ", config.drop_policy()));
  }
  {
    absl::MutexLock lock(&mu_);
    if (!status.ok()) {
      FinishLocked(actions, status);
    } else {
      configured_ = true;
      prompt_ = config.prompt();
      calibration_ = config.calibration();
      run_options_ = *run_options;
      policy_ = config.drop_policy() == v1::DROP_POLICY_QUEUE ? v1::DROP_POLICY_QUEUE
                                                              : v1::DROP_POLICY_LATEST_ONLY;
      const ServiceOptions& o = service_->options();
      max_queued_ = config.max_queued_frames() == 0
                        ? o.default_max_queued_frames
                        : std::min(config.max_queued_frames(), o.max_queued_frames_limit);
      stream_id_ = config.stream_id().empty() ? service_->NextRequestId("s") : config.stream_id();
      spdlog::debug("rid={} stream opened: policy {}, max_queued_frames {}", stream_id_,
                    v1::DropPolicy_Name(policy_), max_queued_);
    }
  }
  Run(actions);
}

void StreamReactor::HandleFrame(std::unique_ptr<v1::Frame> frame) {
  auto owned = std::make_unique<Slot>();
  Slot* slot = owned.get();
  slot->sequence = frame->sequence();
  slot->capture_time_us = frame->capture_time_us();
  slot->arrival = service_->clock().Now();
  Actions actions;
  JobSpec spec;
  bool submit = false;
  {
    absl::MutexLock lock(&mu_);
    // A read that completed as the call ended (a cancel, a failed write): no answer can
    // be sent any more, so the frame is not decoded nor run.
    if (finished_) return;
    slots_.push_back(std::move(owned));
    if (shutting_down_) {
      AnswerLocked(slot, absl::UnavailableError("server is shutting down"));
    } else if (have_sequence_ && slot->sequence <= last_sequence_) {
      AnswerLocked(slot, absl::InvalidArgumentError(absl::StrFormat(
                             "frame.sequence: must increase within a stream, got %d after %d",
                             slot->sequence, last_sequence_)));
    } else {
      have_sequence_ = true;
      last_sequence_ = slot->sequence;
      // A frame's prompt replaces the stream's only when it is valid; an invalid one fails
      // this frame alone, and the next frames keep the prompt in force.
      absl::Status valid;
      if (!frame->prompt().empty()) {
        valid = CheckStreamPrompt(frame->prompt(), "frame.prompt");
        if (valid.ok()) prompt_ = frame->prompt();
      }
      slot->frame = std::move(frame);
      slot->input = std::make_unique<EngineInput>();
      if (valid.ok()) {
        valid = ToEngineInput(slot->frame->image(), slot->frame->radar(), calibration_, prompt_,
                              service_->options().limits, slot->input.get(),
                              "config.prompt (or frame.prompt)", "config.calibration");
      }
      const auto waiting = [&] {
        return std::count_if(slots_.begin(), slots_.end(),
                             [](const auto& s) {
                               return s->state == Slot::State::kWaiting && !s->superseded;
                             }) -
               1;  // minus this frame
      };
      if (!valid.ok()) {
        AnswerLocked(slot, valid);
      } else if (policy_ == v1::DROP_POLICY_QUEUE && waiting() >= static_cast<long>(max_queued_)) {
        service_->metrics().stream_frames_dropped_queue_full().Increment();
        AnswerLocked(slot, absl::ResourceExhaustedError(absl::StrFormat(
                               "stream queue is full: %d frames waiting (max_queued_frames %d)",
                               waiting(), max_queued_)));
      } else {
        submit = true;
        ++refs_;
        spec.priority = batcher::Priority::kStream;
        spec.deadline = deadline_;
        spec.request_id = absl::StrCat(stream_id_, "/", slot->sequence);
        spec.run_options = run_options_;
        slot->input->input.map_colors = run_options_.color_check;
        InferencePipeline* pipeline = service_->pipeline();
        spec.prepare = [this, pipeline, slot] {
          {
            absl::MutexLock lock(&mu_);
            slot->prep_started = true;
          }
          return pipeline->backend().Prepare(slot->input->input);
        };
        if (policy_ == v1::DROP_POLICY_LATEST_ONLY) {
          spec.on_enqueued = [this, slot] { SupersedeOlderFrames(slot); };
          SupersedeUnpreparedFramesLocked(slot, actions);
        }
        spec.on_start = [this, slot] {
          absl::MutexLock lock(&mu_);
          slot->ran = true;
          if (slot->state == Slot::State::kWaiting) slot->state = Slot::State::kRunning;
        };
        spec.done = [this, slot](absl::StatusOr<JobResult> r) { OnFrameDone(slot, std::move(r)); };
        // The job may be answered before Submit returns (a full queue, a fast failure):
        // the slot stays until its control is stored.
        slot->submitting = true;
      }
    }
    PumpLocked(actions);
  }
  Run(actions);
  if (!submit) return;
  std::shared_ptr<JobControl> control = service_->pipeline()->Submit(std::move(spec));
  actions = Actions{};
  {
    absl::MutexLock lock(&mu_);
    slot->control = control;
    slot->submitting = false;
    if (slot->state == Slot::State::kWaiting && finished_) {
      // The call was cancelled while the control was not yet stored.
      actions.cancel = {control};
      actions.cancel_status = CancelledCallStatus();
    }
    PumpLocked(actions);
  }
  Run(actions);
}

void StreamReactor::SupersedeOlderFrames(Slot* slot) {
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    // Superseded itself already (a still newer frame was queued first): that one has
    // displaced the older frames too.
    if (finished_ || slot->superseded) return;
    for (auto& s : slots_) {
      if (s.get() == slot) break;  // only frames that came before this one
      if (s->state != Slot::State::kWaiting || s->superseded) continue;
      MarkSupersededLocked(s.get(), *slot, actions);
    }
  }
  Run(actions);
}

void StreamReactor::MarkSupersededLocked(Slot* older, const Slot& newer, Actions& actions) {
  older->superseded = true;
  older->superseded_by = newer.sequence;
  if (older->control) actions.cancel.push_back(older->control);
  actions.cancel_status =
      absl::CancelledError(absl::StrCat("superseded by frame ", newer.sequence));
}

void StreamReactor::SupersedeUnpreparedFramesLocked(Slot* slot, Actions& actions) {
  Slot* fallback = nullptr;
  for (auto& s : slots_) {
    if (s.get() == slot) break;
    if (s->state != Slot::State::kWaiting || s->superseded || s->prep_started) continue;
    // Reads are sequential: every older frame's Submit has returned and its control is
    // stored, so the cancel reaches it.
    if (fallback != nullptr) MarkSupersededLocked(fallback, *slot, actions);
    fallback = s.get();
  }
}

void StreamReactor::OnFrameDone(Slot* slot, absl::StatusOr<JobResult> result) {
  const double total_ms = absl::ToDoubleMilliseconds(service_->clock().Now() - slot->arrival);
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    absl::Status status = result.status();
    if (status.ok()) {
      v1::StreamResponse& a = slot->answer;
      ResponseTimings t{
          result->queue_ms, result->preprocess_ms, result->inference_ms, result->postprocess_ms,
          total_ms,         result->batch_size};
      status = FillResponse(result->output, t, result->energy_joules, service_->model_version(),
                            absl::StrCat(stream_id_, "/", slot->sequence), a.mutable_result());
      if (status.ok()) {
        a.set_sequence(slot->sequence);
        a.set_capture_time_us(slot->capture_time_us);
        a.set_status_code(0);
        slot->state = Slot::State::kReady;
        CountFrameLocked(a);
      } else {
        a.clear_result();
      }
    }
    if (!status.ok()) AnswerLocked(slot, status);
    // A frame that never ran (superseded, refused, cancelled in a queue) has no latency.
    if (slot->ran) {
      service_->metrics().request_duration(Method::kGroundStream).Observe(total_ms * 1e-3);
    }
    slot->input.reset();  // release the frame's bytes early
    slot->frame.reset();
    PumpLocked(actions);
  }
  Run(actions);
  Unref();
}

void StreamReactor::AnswerLocked(Slot* slot, const absl::Status& status) {
  v1::StreamResponse& a = slot->answer;
  a.set_sequence(slot->sequence);
  a.set_capture_time_us(slot->capture_time_us);
  if (slot->superseded && status.code() == absl::StatusCode::kCancelled) {
    a.set_dropped(true);
    a.set_superseded_by(slot->superseded_by);
    // As CountFrameLocked: a frame left behind by a finished call is no answer.
    if (!finished_) service_->metrics().stream_frames_dropped_superseded().Increment();
  }
  a.set_status_code(static_cast<int32_t>(status.code()));
  a.set_status_message(std::string(status.message()));
  slot->state = Slot::State::kReady;
  slot->input.reset();  // an answered frame keeps no bytes while it waits to be written
  slot->frame.reset();
  if (!status.ok() && !a.dropped()) {
    spdlog::debug("rid={}/{} frame answered {}", stream_id_, slot->sequence, status.ToString());
  }
  CountFrameLocked(a);
}

void StreamReactor::CountFrameLocked(const v1::StreamResponse& answer) {
  // Once the call is over no answer is sent any more (the client cancelled, say): the
  // frames it leaves behind are not answers.
  if (finished_) return;
  service_->metrics().StreamFrames(answer.status_code()).Increment();
}

void StreamReactor::PumpLocked(Actions& actions) {
  if (finished_) return;
  if (!writing_ && !slots_.empty() && slots_.front()->state == Slot::State::kReady &&
      !slots_.front()->submitting) {
    const v1::StreamResponse answer = std::move(slots_.front()->answer);
    slots_.pop_front();
    bool own_buffer = false;
    outgoing_bytes_.Clear();  // the last answer's: Serialize wants an empty buffer
    const grpc::Status serialized = grpc::SerializationTraits<v1::StreamResponse>::Serialize(
        answer, &outgoing_bytes_, &own_buffer);
    if (!serialized.ok()) {  // over protobuf's 2 GiB: cannot happen with the size limits
      FinishLocked(actions,
                   absl::InternalError(absl::StrCat("GroundStream: cannot serialize an answer: ",
                                                    serialized.error_message())));
      return;
    }
    writing_ = true;
    // Under mu_, as gRPC's route_guide callback example does: reactions never run
    // inline from StartWrite/Finish, so this cannot re-enter.
    StartWrite(&outgoing_bytes_);
    return;
  }
  if (writing_ || !slots_.empty()) return;
  if (read_done_) {
    FinishLocked(actions, end_status_);
  } else if (shutting_down_) {
    FinishLocked(actions, absl::UnavailableError("server is shutting down"));
  }
}

void StreamReactor::FinishLocked(Actions&, absl::Status status) {
  if (finished_) return;
  finished_ = true;
  final_status_ = status;
  if (!status.ok()) spdlog::debug("rid={} stream finished: {}", stream_id_, status.ToString());
  Finish(ToGrpcStatus(status));
}

void StreamReactor::Run(Actions& actions) {
  // Cancel may end a job synchronously, whose completion takes mu_: never under mu_.
  for (auto& c : actions.cancel) c->Cancel(actions.cancel_status);
}

void StreamReactor::OnWriteDone(bool ok) {
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    if (!ok) {
      FinishLocked(actions, absl::CancelledError("GroundStream: writing an answer failed"));
    } else {
      if (read_paused_ && !finished_ && !shutting_down_ && slots_.size() < kMaxPendingSlots) {
        read_paused_ = false;
        StartRead(&incoming_bytes_);
      }
      PumpLocked(actions);
    }
  }
  Run(actions);
}

void StreamReactor::BeginShutdown() {
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    shutting_down_ = true;
    PumpLocked(actions);
  }
  Run(actions);
}

void StreamReactor::OnCancel() {
  Actions actions;
  {
    absl::MutexLock lock(&mu_);
    for (auto& s : slots_) {
      if (s->state == Slot::State::kWaiting && s->control) actions.cancel.push_back(s->control);
    }
    const absl::Status status = CancelledCallStatus();
    actions.cancel_status = status;
    FinishLocked(actions, status);
    // A client that cancels with nothing pending ends the reads first, so the call has
    // already finished OK here; the client saw the cancellation, and that is what counts.
    final_status_ = status;
  }
  Run(actions);
}

void StreamReactor::OnDone() {
  if (registered_) service_->UnregisterStream(this);
  int code = 0;
  {
    absl::MutexLock lock(&mu_);
    code = static_cast<int>(final_status_.code());
  }
  // Counted here, not at Finish: only now is it known whether the client got that status.
  service_->metrics().Requests(Method::kGroundStream, code).Increment();
  service_->metrics().in_flight(Method::kGroundStream).Decrement();
  Unref();
}

absl::Status StreamReactor::CancelledCallStatus() const {
  const absl::Time now = service_->clock().Now();
  return CancelStatus(arrival_, deadline_, now, "stream cancelled by the client",
                      service_->drain_over(now));
}

void StreamReactor::Unref() {
  bool last = false;
  {
    absl::MutexLock lock(&mu_);
    last = --refs_ == 0;
  }
  if (last) delete this;
}

}  // namespace potamoi::server
