// One GroundStream call: a bidirectional reactor that turns frames into pipeline jobs and
// writes one answer per frame, in the order the frames came (sequence order).
//
// State machine (all under mu_):
//   configuring  the first message must be a StreamConfig, else INVALID_ARGUMENT;
//   streaming    each Frame becomes a Slot at the back of slots_:
//                  bad frame (sequence not increasing, bad image, ...) -> answered at once
//                  with its own status; the stream goes on;
//                  LATEST_ONLY: a newer frame, once it is in the batch queue, supersedes
//                  the frames still waiting (not yet in a running batch); those are
//                  answered dropped = true;
//                  QUEUE: beyond max_queued_frames waiting, RESOURCE_EXHAUSTED for it;
//                Answers leave from the front of slots_ only, one write at a time, so they
//                come in order even when batches finish out of order;
//   finishing    the client half-closed (OK), sent a second config, an empty message or
//                one that does not parse as a StreamRequest (INVALID_ARGUMENT), the server is
//                shutting down (UNAVAILABLE: no more reads), the call was cancelled (CANCELLED) or
//                a write failed; Finish is called once every frame read is answered and written (at
//                once when cancelled).
// The reactor deletes itself once gRPC's OnDone has run and every job has called back.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "potamoi/v1/grounding.grpc.pb.h"
#include "server/service/pipeline.h"
#include "server/service/proto_conversion.h"

namespace potamoi::server {

class GroundingService;

// Raw bytes each way (see GroundingServiceBase): the reactor parses what it reads and
// serializes what it writes.
class StreamReactor final : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  StreamReactor(GroundingService* service, grpc::CallbackServerContext* context);
  ~StreamReactor() override;

  void Start();  // called once by the handler
  void BeginShutdown();

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  struct Slot {
    uint64_t sequence = 0;
    int64_t capture_time_us = 0;
    absl::Time arrival;
    enum class State { kWaiting, kRunning, kReady } state = State::kWaiting;
    bool superseded = false;
    bool submitting = false;    // Submit has not returned: the slot must stay
    bool ran = false;           // its batch started (a superseded frame may still have run)
    bool prep_started = false;  // a preprocessing worker has taken it
    uint64_t superseded_by = 0;
    std::shared_ptr<JobControl> control;
    std::unique_ptr<v1::Frame> frame;  // owns the bytes `input` borrows
    std::unique_ptr<EngineInput> input;
    v1::StreamResponse answer;
  };
  // What to do once the lock is released: cancelling can complete a job synchronously,
  // and completions take mu_.
  struct Actions {
    std::vector<std::shared_ptr<JobControl>> cancel;
    absl::Status cancel_status;
  };

  // Reads stop and the stream ends with `error` once the frames already read are answered.
  void EndReadsWithError(absl::Status error) ABSL_LOCKS_EXCLUDED(mu_);
  // CheckPrompt, then the model's tokenizer (InferenceBackend::CheckPrompt), with `field`
  // in the message.
  absl::Status CheckStreamPrompt(const std::string& prompt, const std::string& field) const;
  void HandleConfig(const v1::StreamConfig& config);
  void HandleFrame(std::unique_ptr<v1::Frame> frame);
  // LATEST_ONLY: once `slot`'s frame is in the batch queue, the frames before it still
  // waiting make way. Not earlier: a frame that fails before it is queued (refused, or
  // found corrupt when decoded) must not cost the stream the frame it had.
  void SupersedeOlderFrames(Slot* slot) ABSL_LOCKS_EXCLUDED(mu_);
  // LATEST_ONLY, as `slot` arrives: of the older frames no preprocessing worker has taken,
  // only the newest stays (the fallback if `slot` fails to decode); the others could only
  // ever be superseded, and would hold places in the shared preprocessing queue meanwhile.
  void SupersedeUnpreparedFramesLocked(Slot* slot, Actions& actions)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Marks a waiting `older` frame as made way for `newer`, and queues its job's cancel.
  void MarkSupersededLocked(Slot* older, const Slot& newer, Actions& actions)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void OnFrameDone(Slot* slot, absl::StatusOr<JobResult> result);
  // Starts the next write, or Finishes when nothing is left. 'mu_' must be held.
  void PumpLocked(Actions& actions) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void FinishLocked(Actions& actions, absl::Status status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Run(Actions& actions) ABSL_LOCKS_EXCLUDED(mu_);
  // Answers a slot without running it. 'mu_' must be held.
  void AnswerLocked(Slot* slot, const absl::Status& status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void CountFrameLocked(const v1::StreamResponse& answer) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // How the call ends when gRPC cancels it now: at its deadline, or by the client.
  absl::Status CancelledCallStatus() const;
  void Unref();

  GroundingService* const service_;
  grpc::CallbackServerContext* const context_;
  const absl::Time arrival_;
  const absl::Time deadline_;  // the call's, on the service's clock
  std::string stream_id_;
  grpc::ByteBuffer incoming_bytes_;  // the read buffer; only touched between reads
  v1::StreamRequest incoming_;       // parsed from it
  grpc::ByteBuffer outgoing_bytes_;  // the write buffer; only touched while writing_

  absl::Mutex mu_;
  int refs_ ABSL_GUARDED_BY(mu_) = 2;  // Start and OnDone, plus one per job in flight
  bool configured_ ABSL_GUARDED_BY(mu_) = false;
  bool read_done_ ABSL_GUARDED_BY(mu_) = false;   // no more reads: half-close or protocol error
  absl::Status end_status_ ABSL_GUARDED_BY(mu_);  // how the call ends once read_done_ (OK)
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  absl::Status final_status_ ABSL_GUARDED_BY(mu_);  // what the client got; counted in OnDone
  bool shutting_down_ ABSL_GUARDED_BY(mu_) = false;
  bool registered_ = false;
  // Backpressure: with this many frames unanswered or unwritten (a client that sends but
  // does not read), the next read waits until a write completes.
  static constexpr size_t kMaxPendingSlots = 256;
  bool read_paused_ ABSL_GUARDED_BY(mu_) = false;
  // Stream settings from the config message.
  std::string prompt_ ABSL_GUARDED_BY(mu_);
  v1::Calibration calibration_ ABSL_GUARDED_BY(mu_);
  engine::RunOptions run_options_ ABSL_GUARDED_BY(mu_);
  v1::DropPolicy policy_ ABSL_GUARDED_BY(mu_) = v1::DROP_POLICY_LATEST_ONLY;
  uint32_t max_queued_ ABSL_GUARDED_BY(mu_) = 8;
  bool have_sequence_ ABSL_GUARDED_BY(mu_) = false;
  uint64_t last_sequence_ ABSL_GUARDED_BY(mu_) = 0;
  std::deque<std::unique_ptr<Slot>> slots_ ABSL_GUARDED_BY(mu_);
};

}  // namespace potamoi::server
