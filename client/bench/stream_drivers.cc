// GroundStream load: closed loop (N streams, one frame in flight on each) and open loop
// (S streams, each sending frames at its share of the rate from a writer thread while a
// reader thread collects the answers).
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "client/bench/drivers.h"

namespace potamoi::client::bench::internal {
namespace {

using StreamRw = grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>;

int64_t UnixMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// One GroundStream call. Open() sends the config; the context is cancellable from any
// thread through Cancel().
class StreamSession {
 public:
  explicit StreamSession(rpc::Connection& conn) {
    // A stream lives as long as the level: token only, no per-call deadline.
    conn.ConfigureContext(&ctx_, std::chrono::system_clock::time_point::max());
    rw_ = conn.NextStub()->GroundStream(&ctx_);
  }
  bool Open(const v1::StreamConfig& config) {
    v1::StreamRequest req;
    *req.mutable_config() = config;
    return rw_->Write(req);
  }
  bool Send(const v1::Frame& frame, uint64_t sequence) {
    v1::StreamRequest req;
    *req.mutable_frame() = frame;
    req.mutable_frame()->set_sequence(sequence);
    req.mutable_frame()->set_capture_time_us(UnixMicros());
    return rw_->Write(req);
  }
  bool Receive(v1::StreamResponse* resp) { return rw_->Read(resp); }
  void WritesDone() { rw_->WritesDone(); }
  grpc::Status Finish() { return rw_->Finish(); }
  void Cancel() { ctx_.TryCancel(); }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<StreamRw> rw_;
};

void FillFromStream(const v1::StreamResponse& r, RequestRecord* rec) {
  rec->status_code = r.status_code();
  rec->dropped = r.dropped();
  if (r.status_code() == 0 && !r.dropped()) FillFromResponse(r.result(), rec);
}

// Shared stop/cancel logic: Stop waits up to drain_s for the outstanding frames, then
// cancels every live session and joins.
class StreamDriverBase : public Driver {
 protected:
  using Driver::Driver;

  void Register(StreamSession* s) {
    std::lock_guard<std::mutex> lock(mu_);
    live_.push_back(s);
    // Opened after Stop's cancel sweep (it raced with the worker's stop check): cancelled
    // here, or a server holding it open would hang Finish, out of Stop's reach.
    if (stop_) s->Cancel();
  }
  void Unregister(StreamSession* s) {
    std::lock_guard<std::mutex> lock(mu_);
    std::erase(live_, s);
  }
  void StopAndJoin() {
    {
      // Under mu_, as SleepUntil tests stop_ under it: the notify cannot be missed.
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(options_.drain_s));
    while (outstanding_.load() > 0 && Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (StreamSession* s : live_) s->Cancel();
    }
    for (auto& t : threads_) t.join();
  }
  // Sleeps until `t` or Stop, whichever is first; false on Stop.
  bool SleepUntil(Clock::time_point t) {
    std::unique_lock<std::mutex> lock(mu_);
    return !cv_.wait_until(lock, t, [this] { return stop_.load(); });
  }
  const v1::Frame& FrameAt(uint64_t i) const {
    return workload_.frames[i % workload_.frames.size()];
  }

  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<StreamSession*> live_ ABSL_GUARDED_BY(mu_);
  std::vector<std::thread> threads_;
};

class ClosedStreamDriver : public StreamDriverBase {
 public:
  ClosedStreamDriver(rpc::Connection& conn, const Workload& w, const LevelSpec& spec,
                     const LoadOptions& o, Recorder& rec)
      : StreamDriverBase(conn, w, o, rec), streams_(spec.concurrency) {}

  void Start() override {
    for (int i = 0; i < streams_; ++i) threads_.emplace_back([this, i] { Work(i); });
  }
  void Stop() override { StopAndJoin(); }

 private:
  void Work(int worker) {
    uint64_t frame_index = static_cast<uint64_t>(worker);
    while (!stop_.load() && !budget_.spent()) {
      StreamSession session(conn_);
      Register(&session);
      bool broken = !session.Open(workload_.stream_config);
      bool in_flight = false;  // `rec` was sent and not answered
      RequestRecord rec;
      uint64_t sequence = 1;
      while (!broken && !stop_.load() && Reserve()) {
        rec = RequestRecord{};
        rec.scheduled = rec.sent = Clock::now();
        ++sent_;
        in_flight = true;
        v1::StreamResponse resp;
        if (!session.Send(FrameAt(frame_index++), sequence) ||
            !ReceiveAnswer(session, sequence, &resp)) {
          broken = true;
          break;
        }
        ++sequence;
        rec.done = Clock::now();
        FillFromStream(resp, &rec);
        recorder_.Add(rec);
        in_flight = false;
        --outstanding_;
      }
      if (!broken) {
        session.WritesDone();
        // Finish expects every message read first; nothing is due, so this only meets the
        // end of the stream (or whatever a server sends unasked).
        v1::StreamResponse unasked;
        while (session.Receive(&unasked)) {
        }
      }
      // Finish waits for the server to close the stream: still registered, so that Stop
      // can cancel a server that never does.
      const grpc::Status st = session.Finish();
      Unregister(&session);
      if (!broken) continue;
      // The frame in flight (or, when none, the stream itself) failed with the stream's
      // status; retry with a new stream after a pause.
      if (!in_flight) rec.scheduled = rec.sent = Clock::now();
      rec.done = Clock::now();
      rec.status_code = st.ok() ? grpc::StatusCode::UNKNOWN : st.error_code();
      recorder_.Add(rec);
      if (in_flight) --outstanding_;
      if (!SleepUntil(Clock::now() + std::chrono::milliseconds(100))) return;
    }
  }

  // Reads up to the answer to `sequence`, passing over any message for another frame (a
  // server may repeat itself): pairing by order would give a frame another's latency.
  static bool ReceiveAnswer(StreamSession& session, uint64_t sequence, v1::StreamResponse* resp) {
    while (session.Receive(resp)) {
      if (resp->sequence() == sequence) return true;
    }
    return false;
  }

  const int streams_;
};

class OpenStreamDriver : public StreamDriverBase {
 public:
  OpenStreamDriver(rpc::Connection& conn, const Workload& w, const LevelSpec& spec,
                   const LoadOptions& o, Recorder& rec)
      : StreamDriverBase(conn, w, o, rec), spec_(spec) {}

  void Start() override {
    const int streams = std::max(1, spec_.concurrency);
    for (int i = 0; i < streams; ++i) {
      // RunLevel has validated rate and arrivals.
      auto schedule =
          ArrivalSchedule::Create(spec_.arrivals, spec_.rate / streams, options_.seed + i);
      // Stream i starts i/rate later, so that constant arrivals interleave evenly across
      // the streams instead of all streams sending at the same instants.
      const auto phase = std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(i / spec_.rate));
      threads_.emplace_back(
          [this, i, phase, s = *std::move(schedule)]() mutable { Work(i, phase, s); });
    }
  }
  void Stop() override { StopAndJoin(); }

 private:
  struct Pending {
    std::mutex mu;
    std::map<uint64_t, RequestRecord> by_sequence ABSL_GUARDED_BY(mu);
    bool reader_done ABSL_GUARDED_BY(mu) = false;  // the stream is over: nothing more comes
  };

  // Sends on one stream after another: a stream that fails (refused config, server
  // restart) is recorded and reopened after a pause, as the closed loop does, so that a
  // broken stream shows as errors rather than as a silent stream.
  void Work(int stream, Clock::duration phase, ArrivalSchedule& schedule) {
    const Clock::time_point t0 = Clock::now() + phase;
    uint64_t frame_index = static_cast<uint64_t>(stream);
    while (!stop_.load() && !budget_.spent()) {
      if (RunSession(t0, schedule, frame_index)) return;
      if (!SleepUntil(Clock::now() + std::chrono::milliseconds(100))) return;
    }
  }

  // One stream until Stop or the budget ends it (true) or it breaks (false).
  bool RunSession(Clock::time_point t0, ArrivalSchedule& schedule, uint64_t& frame_index) {
    StreamSession session(conn_);
    Register(&session);
    Pending pending;
    const size_t max_pending =
        static_cast<size_t>(std::max(1, options_.max_inflight / std::max(1, spec_.concurrency)));
    std::thread reader([&] { Read(session, pending); });
    const Clock::time_point opened = Clock::now();
    uint64_t sequence = 1;
    bool ok = session.Open(workload_.stream_config);
    bool ended = false;   // by Stop or the budget, not by a failure
    bool broken = false;  // the reader saw the stream end while we were sending
    while (ok) {
      const auto scheduled = t0 + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(schedule.Next()));
      if (!SleepUntil(scheduled)) {
        ended = true;
        break;
      }
      if (!WaitForRoom(pending, max_pending)) {
        // A stream that broke with frames pending is recorded and reopened below; waiting
        // for room on it would stall this stream until the level ends.
        if (stop_.load()) {
          ended = true;
        } else {
          broken = true;
        }
        break;
      }
      if (!Reserve()) {
        ended = true;
        break;
      }
      RequestRecord rec;
      rec.scheduled = scheduled;
      rec.sent = Clock::now();
      if (rec.sent - scheduled > std::chrono::milliseconds(1)) ++late_;
      {
        std::lock_guard<std::mutex> lock(pending.mu);
        pending.by_sequence[sequence] = rec;
      }
      ++sent_;
      ok = session.Send(FrameAt(frame_index++), sequence++);
    }
    if (ok && !broken) session.WritesDone();
    reader.join();  // ends when the server closes the stream or Stop cancels it
    Unregister(&session);
    const grpc::Status st = session.Finish();
    // Frames never answered fail with the stream's status.
    std::lock_guard<std::mutex> lock(pending.mu);
    const bool none_pending = pending.by_sequence.empty();
    for (auto& [seq, rec] : pending.by_sequence) {
      rec.done = Clock::now();
      rec.status_code = st.ok() ? grpc::StatusCode::CANCELLED : st.error_code();
      recorder_.Add(rec);
      --outstanding_;
    }
    if (ended) return true;
    if (none_pending && !st.ok()) {
      // The stream failed with no frame of ours waiting (its config was refused, say):
      // the attempt itself is the error.
      RequestRecord rec;
      rec.scheduled = rec.sent = opened;
      rec.done = Clock::now();
      rec.status_code = st.error_code();
      recorder_.Add(rec);
    }
    return false;
  }

  void Read(StreamSession& session, Pending& pending) {
    v1::StreamResponse resp;
    while (session.Receive(&resp)) {
      const Clock::time_point done = Clock::now();
      std::lock_guard<std::mutex> lock(pending.mu);
      auto it = pending.by_sequence.find(resp.sequence());
      if (it == pending.by_sequence.end()) continue;  // not ours (should not happen)
      RequestRecord rec = it->second;
      pending.by_sequence.erase(it);
      rec.done = done;
      FillFromStream(resp, &rec);
      recorder_.Add(rec);
      --outstanding_;
    }
    std::lock_guard<std::mutex> lock(pending.mu);
    pending.reader_done = true;
  }

  // Waits until fewer than max_pending frames await answers: true then; false on Stop or
  // when the reader has ended (the stream broke).
  bool WaitForRoom(Pending& p, size_t max_pending) {
    while (!stop_.load()) {
      {
        std::lock_guard<std::mutex> lock(p.mu);
        if (p.reader_done) return false;
        if (p.by_sequence.size() < max_pending) return true;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return false;
  }

  const LevelSpec spec_;
};

}  // namespace

std::unique_ptr<Driver> MakeClosedStreamDriver(rpc::Connection& conn, const Workload& w,
                                               const LevelSpec& spec, const LoadOptions& o,
                                               Recorder& rec) {
  return std::make_unique<ClosedStreamDriver>(conn, w, spec, o, rec);
}

std::unique_ptr<Driver> MakeOpenStreamDriver(rpc::Connection& conn, const Workload& w,
                                             const LevelSpec& spec, const LoadOptions& o,
                                             Recorder& rec) {
  return std::make_unique<OpenStreamDriver>(conn, w, spec, o, rec);
}

}  // namespace potamoi::client::bench::internal
