// `potamoi-client stream`: sends frames over GroundStream at --fps and prints, per frame,
// the latency (from the frame's send time) and whether it was dropped; optional overlays.
// A stream the server ends UNAVAILABLE (a drain, a lost connection) before every frame
// was sent is reopened on the next target, up to --reopen times, with the frames not sent.
#include <condition_variable>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/bench/stats.h"
#include "client/commands/command.h"
#include "client/commands/input_source.h"
#include "client/commands/overlay_util.h"
#include "client/internal/status_macros.h"
#include "client/output/table.h"
#include "client/rpc/inputs.h"
#include "data/file_io.h"
#include "nlohmann/json.hpp"

namespace potamoi::client {
namespace {

using Clock = std::chrono::steady_clock;

struct FrameRecord {
  uint64_t sequence = 0;
  size_t input = 0;
  Clock::time_point sent;
  bool answered = false;
  int status_code = 0;
  std::string status_message;
  bool dropped = false;
  uint64_t superseded_by = 0;
  double latency_ms = 0;
  int targets = 0;
  double queue_ms = 0, server_total_ms = 0;
};

class StreamCommand : public Command {
 public:
  StreamCommand() {
    inputs_.split = "all";  // a stream plays every frame of the dataset by default
    inputs_.limit = 0;
  }

  CLI::App* Register(CLI::App& app) override {
    CLI::App* cmd = app.add_subcommand("stream", "stream frames over GroundStream at a frame rate");
    cmd->add_option("--fps", fps_, "frames per second")
        ->check(kFiniteNumber)
        ->check(CLI::Range(0.01, 1000.0))
        ->capture_default_str();
    cmd->add_option("--drop-policy", drop_policy_, "server-side policy when frames pile up")
        ->check(CLI::IsMember({"latest", "queue"}))
        ->capture_default_str();
    cmd->add_option("--max-queued", max_queued_, "queue policy bound (0 = server default)");
    cmd->add_option("--count", count_, "frames to send, cycling over the inputs (0 = one pass)")
        ->check(CLI::Range(0, 1000000));
    cmd->add_option("--drain-s", drain_s_,
                    "after the last frame, wait at most this long for the other answers, then "
                    "cancel and count them unanswered")
        ->check(kFiniteNumber)
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    cmd->add_option("--reopen", reopen_,
                    "when the server ends the stream UNAVAILABLE (a drain) before the last "
                    "frame, open a new one on the next --target this many times at most, "
                    "after the --backoff-ms backoff; frames it left unanswered stay unanswered")
        ->check(CLI::Range(0, 1000))
        ->capture_default_str();
    cmd->add_option("--overlay-dir", overlay_dir_, "write each answered frame drawn as PNG here");
    cmd->add_option("--json", json_, "write per-frame records and the summary as JSON");
    cmd->add_flag("--quiet,-q", quiet_, "summary only, no per-frame lines");
    AddInputFlags(cmd, &inputs_);
    AddGroundOptionFlags(cmd, &flags_);
    cmd->footer(
        "Examples:\n"
        "  potamoi-client stream --dataset data/synth --fps 10 --drop-policy latest\n"
        "  potamoi-client stream --frames-dir cam/ --calib cam.txt --prompt \"boats\" --fps 5 \\\n"
        "      --drop-policy queue --overlay-dir out/");
    return cmd;
  }

  absl::Status Run(const GlobalOptions& global) override {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(LoadedInputs loaded, LoadInputs(inputs_, true));
    const std::vector<rpc::FrameInput>& inputs = loaded.frames;
    inputs_description_ = loaded.description;
    POTAMOI_CLIENT_RETURN_IF_ERROR(CheckOneCalibration(inputs));
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<rpc::Connection> conn, Connect(global, 0));
    const size_t total = count_ > 0 ? static_cast<size_t>(count_) : inputs.size();
    records_.assign(total, FrameRecord{});
    if (!quiet_) PrintHeader(total);
    start_ = Clock::now();
    size_t answered = 0;
    // Overlays are drawn after the stream: drawing between reads would delay the next
    // answers and add to their measured latency.
    std::vector<std::pair<const FrameRecord*, v1::GroundResponse>> to_draw;
    StreamEnd end = OneStream(*conn, inputs, total, &answered, &to_draw);
    while (end.status.error_code() == grpc::StatusCode::UNAVAILABLE && stalled_ == Stall::kNone &&
           next_frame_ < total && reopened_ < reopen_) {
      ++reopened_;
      const auto delay = rpc::RandomBackoffDelay(global.connection.retry, reopened_);
      std::cerr << "stream: the server ended the stream (UNAVAILABLE: "
                << end.status.error_message() << ") at frame " << next_frame_ << " of " << total
                << "; reopening (" << reopened_ << " of " << reopen_ << ") in " << delay.count()
                << " ms\n";
      std::this_thread::sleep_for(delay);
      lost_ = Sent() - answered;  // sent on the streams that ended: never answered now
      end = OneStream(*conn, inputs, total, &answered, &to_draw);
    }
    const grpc::Status& st = end.status;
    const bool config_ok = end.config_ok;
    const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
    for (const auto& [r, result] : to_draw) {
      const std::string name = absl::StrCat(r->sequence, "_", inputs[r->input].id, ".png");
      absl::Status s =
          WriteOverlay(std::filesystem::path(overlay_dir_) / name, inputs[r->input], result);
      if (!s.ok()) std::cerr << "stream: overlay " << name << ": " << s << "\n";
    }
    PrintSummary(seconds);
    POTAMOI_CLIENT_RETURN_IF_ERROR(WriteJson(inputs, seconds));
    // The frames a reopen left behind (sent on a stream that ended) are in the summary;
    // the checks below are about the last stream.
    const size_t due = total - lost_;
    if (stalled_ == Stall::kWrite) {
      return absl::DeadlineExceededError(
          absl::StrCat("GroundStream: the server took no frame for --drain-s ", drain_s_, " s (",
                       answered, " of ", total, " frames answered); the stream was cancelled"));
    }
    if (stalled_ == Stall::kAnswers && answered < due) {
      return absl::DeadlineExceededError(absl::StrCat(
          "GroundStream: ", due - answered, " of ", total, " frames unanswered --drain-s ",
          drain_s_, " s after the last was sent; the stream was cancelled"));
    }
    if (stalled_ == Stall::kClose && answered == due) {
      return absl::DeadlineExceededError(absl::StrCat(
          "GroundStream: every frame was answered, but the server did not end the stream "
          "within --drain-s ",
          drain_s_, " s; the stream was cancelled"));
    }
    if (!st.ok() && answered < due) return FromGrpc(st, "GroundStream");
    if (!config_ok)
      return absl::UnavailableError("GroundStream: the stream closed before the config was sent");
    if (answered < due) {
      // Counted as the summary counts: frames never sent are not unanswered ones.
      const size_t sent = Sent();
      const size_t unanswered = sent >= lost_ + answered ? sent - lost_ - answered : 0;
      return absl::InternalError(
          absl::StrCat("GroundStream: the server ended the stream with OK after ", sent, " of ",
                       total, " frames were sent, ", unanswered, " of them unanswered"));
    }
    return NoFrameGroundedStatus();
  }

  // A stream whose every answer is an error (a frame the server cannot decode, a prompt
  // it refuses, a broken model) fails the command with the first error's code; some
  // errors among grounded frames (a full QUEUE, say) only show in the summary.
  absl::Status NoFrameGroundedStatus() const {
    if (counts_.ok > 0 || counts_.errors == 0) return absl::OkStatus();
    for (const FrameRecord& r : records_) {
      if (r.sequence == 0 || !r.answered || r.dropped || r.status_code == 0) continue;
      const bool canonical = r.status_code > 0 && r.status_code <= 16;
      return absl::Status(
          canonical ? static_cast<absl::StatusCode>(r.status_code) : absl::StatusCode::kUnknown,
          absl::StrCat("GroundStream: no frame grounded, ", counts_.errors, " of ",
                       counts_.answered, " answers are errors; the first, frame ", r.sequence, ": ",
                       r.status_message));
    }
    return absl::OkStatus();
  }

 private:
  struct StreamEnd {
    grpc::Status status;
    bool config_ok = false;
  };

  // One GroundStream from frame next_frame_ on: a writer thread sends the frames on
  // schedule, this one reads the answers, a watchdog cancels a stalled server. Adds the
  // answers to *answered and the frames to draw to *to_draw.
  StreamEnd OneStream(rpc::Connection& conn, const std::vector<rpc::FrameInput>& inputs,
                      size_t total, size_t* answered,
                      std::vector<std::pair<const FrameRecord*, v1::GroundResponse>>* to_draw) {
    Progress([&] {
      config_sent_ = ready_ = stop_ = false;
      writing_ = writer_done_ = closing_ = watch_stop_ = false;
    });
    grpc::ClientContext ctx;
    conn.ConfigureContext(&ctx, std::chrono::system_clock::time_point::max());
    auto rw = conn.NextStub()->GroundStream(&ctx);
    const size_t first_frame = next_frame_;
    v1::StreamRequest first;
    *first.mutable_config() = Config(inputs[first_frame % inputs.size()]);
    std::thread watchdog([&] { Watch(ctx); });
    std::thread writer([&] {
      Write(*rw, inputs, first_frame, total, PacedFrom(first_frame));
      Progress([&] { writer_done_ = true; });
    });
    Progress([&] { writing_ = true; });
    StreamEnd end;
    end.config_ok = rw->Write(first);
    Progress([&] {
      writing_ = false;
      config_sent_ = true;
      ready_ = end.config_ok;
    });
    v1::StreamResponse resp;
    const size_t due = total - lost_;
    while (*answered < due && rw->Read(&resp)) {
      const Clock::time_point done = Clock::now();
      FrameRecord* r = Record(resp, done);
      if (r == nullptr) continue;  // not a frame sent, or one answered already
      ++*answered;
      if (!quiet_) PrintFrame(*r, inputs[r->input]);
      if (!overlay_dir_.empty() && r->status_code == 0 && !r->dropped) {
        to_draw->emplace_back(r, std::move(*resp.mutable_result()));
      }
    }
    Progress([&] { stop_ = true; });
    writer.join();
    // No cancel of our own: reading stops when every frame is answered (the writer has
    // sent WritesDone, so the server finishes) or when the stream is already over, and
    // then Finish returns the server's own status (a cancel here turned a server's
    // INVALID_ARGUMENT or UNAUTHENTICATED into CANCELLED). The watchdog still cancels a
    // server that holds the stream open.
    Progress([&] { closing_ = true; });
    // Finish waits for the status behind the last message: drop whatever the server still
    // sends (a repeated answer, say).
    bool more = *answered == due;
    while (more) more = rw->Read(&resp);
    end.status = rw->Finish();
    Progress([&] { watch_stop_ = true; });
    watchdog.join();
    return end;
  }

  // Frames sent so far, on every stream.
  size_t Sent() {
    std::lock_guard<std::mutex> lock(mu_);
    size_t sent = 0;
    for (const FrameRecord& r : records_) sent += r.sequence != 0;
    return sent;
  }

  v1::StreamConfig Config(const rpc::FrameInput& first) const {
    v1::StreamConfig c;
    c.set_prompt(first.prompt);
    if (first.has_calibration) rpc::FillCalibration(first.calibration, c.mutable_calibration());
    *c.mutable_options() = ToGroundOptions(flags_);
    c.set_drop_policy(drop_policy_ == "queue" ? v1::DROP_POLICY_QUEUE
                                              : v1::DROP_POLICY_LATEST_ONLY);
    c.set_max_queued_frames(max_queued_);
    c.set_stream_id("potamoi-client-stream");
    return c;
  }

  // The schedule's origin (frame i goes out at origin + i / fps) for a stream that starts at
  // first_frame: start_ while on time; after a reopen, shifted by the time lost, so the
  // frames left resume at the frame rate instead of all at once (a burst that a LATEST_ONLY
  // stream would only drop and a QUEUE one refuse past --max-queued).
  Clock::time_point PacedFrom(size_t first_frame) const {
    const auto first_due = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(first_frame / fps_));
    return std::max(start_, Clock::now() - first_due);
  }

  // Sends frame i (from first_frame on) at origin + i / fps;
  // a frame whose prompt differs from the previous one carries it (Frame.prompt replaces
  // the stream's prompt from that frame on).
  void Write(grpc::ClientReaderWriter<v1::StreamRequest, v1::StreamResponse>& rw,
             const std::vector<rpc::FrameInput>& inputs, size_t first_frame, size_t total,
             Clock::time_point origin) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return config_sent_ || stop_; });
      if (!ready_) return;
    }
    std::string prompt = inputs[first_frame % inputs.size()].prompt;
    for (size_t i = first_frame; i < total; ++i) {
      const auto at = origin + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(i / fps_));
      {
        std::unique_lock<std::mutex> lock(mu_);
        if (cv_.wait_until(lock, at, [&] { return stop_; })) return;
      }
      const size_t k = i % inputs.size();
      const bool new_prompt = inputs[k].prompt != prompt;
      prompt = inputs[k].prompt;
      v1::StreamRequest req;
      const int64_t now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count();
      *req.mutable_frame() = rpc::BuildFrame(inputs[k], i + 1, now_us, new_prompt);
      Progress([&] {
        records_[i].sequence = i + 1;
        records_[i].input = k;
        records_[i].sent = Clock::now();
        writing_ = true;
      });
      const bool written = rw.Write(req);
      Progress([&] {
        writing_ = false;
        // The stream closed before this frame went out: it was never sent, so it is not
        // counted as sent and unanswered. (The record is set before the write because the
        // answer can arrive before Write returns.)
        if (!written && !records_[i].answered) records_[i].sequence = 0;
        // A frame answered before its write reported the stream's end is not sent again.
        if (written || records_[i].answered) next_frame_ = i + 1;
      });
      if (!written) return;
    }
    Progress([&] { writing_ = true; });
    rw.WritesDone();
    Progress([&] { writing_ = false; });
  }

  // Applies `change` to the shared state under the lock and restarts the watchdog's clock.
  template <typename Change>
  void Progress(Change change) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      change();
      last_progress_ = Clock::now();
    }
    cv_.notify_all();
  }

  // Cancels the stream when the server stalls it for --drain-s, so that no server can hang
  // the command: a write it does not take, the answers still due after the last frame was
  // sent, or its closing status after the answers.
  void Watch(grpc::ClientContext& ctx) {
    const auto limit =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(drain_s_));
    std::unique_lock<std::mutex> lock(mu_);
    while (!watch_stop_) {
      const Stall due = writing_                ? Stall::kWrite
                        : closing_              ? Stall::kClose
                        : writer_done_ || stop_ ? Stall::kAnswers
                                                : Stall::kNone;
      if (due == Stall::kNone) {
        cv_.wait(lock);
      } else if (Clock::now() >= last_progress_ + limit) {
        stalled_ = due;
        ctx.TryCancel();
        return;
      } else {
        cv_.wait_until(lock, last_progress_ + limit);
      }
    }
  }

  // The frame's record, updated from its answer; nullptr for an answer to no frame sent,
  // or to one answered already (a server may repeat itself).
  FrameRecord* Record(const v1::StreamResponse& resp, Clock::time_point done) {
    std::lock_guard<std::mutex> lock(mu_);
    if (resp.sequence() == 0 || resp.sequence() > records_.size()) return nullptr;
    FrameRecord& r = records_[resp.sequence() - 1];
    if (r.sequence != resp.sequence() || r.answered) return nullptr;
    r.answered = true;
    r.status_code = resp.status_code();
    r.status_message = resp.status_message();
    r.dropped = resp.dropped();
    r.superseded_by = resp.superseded_by();
    r.latency_ms = std::chrono::duration<double, std::milli>(done - r.sent).count();
    r.targets = resp.result().targets_size();
    r.queue_ms = resp.result().timings().queue_ms();
    r.server_total_ms = resp.result().timings().total_ms();
    return &r;
  }

  void PrintHeader(size_t total) const {
    std::cout << "stream: " << total << " frames from " << inputs_description_ << " at " << fps_
              << " fps, drop policy " << drop_policy_ << "\n"
              << "   seq  frame                 status            latency ms  targets  queue ms  "
                 "server ms\n";
  }

  void PrintFrame(const FrameRecord& r, const rpc::FrameInput& in) const {
    std::string status = r.dropped ? absl::StrCat("DROPPED>", r.superseded_by)
                                   : bench::StatusCodeName(r.status_code);
    char line[256];
    std::snprintf(line, sizeof(line), "%6llu  %-20.20s  %-16.16s  %10.1f  %7d  %8.1f  %9.1f",
                  static_cast<unsigned long long>(r.sequence), in.id.c_str(), status.c_str(),
                  r.latency_ms, r.targets, r.queue_ms, r.server_total_ms);
    std::cout << line << std::endl;
  }

  void PrintSummary(double seconds) {
    std::vector<double> lat;
    int64_t sent = 0, answered = 0, dropped = 0, errors = 0, unanswered = 0;
    for (const FrameRecord& r : records_) {
      if (r.sequence == 0) continue;  // never sent: the stream ended first
      ++sent;
      if (!r.answered) {
        ++unanswered;
        continue;
      }
      ++answered;
      if (r.dropped) {
        ++dropped;
      } else if (r.status_code != 0) {
        ++errors;
      } else {
        lat.push_back(r.latency_ms);
      }
    }
    summary_ = bench::ComputePercentiles(lat);
    counts_ = {.sent = sent,
               .answered = answered,
               .ok = static_cast<int64_t>(lat.size()),
               .dropped = dropped,
               .errors = errors,
               .unanswered = unanswered,
               .fps_out = seconds > 0 ? lat.size() / seconds : 0};
    output::Table t({"frames", "answered", "ok", "dropped", "errors", "unanswered", "fps out",
                     "p50 ms", "p90 ms", "p99 ms", "max ms"});
    t.AddRow({std::to_string(sent), std::to_string(answered), std::to_string(lat.size()),
              std::to_string(dropped), std::to_string(errors), std::to_string(unanswered),
              output::FormatFixed(seconds > 0 ? lat.size() / seconds : 0, 2),
              output::FormatFixed(summary_.p50, 1), output::FormatFixed(summary_.p90, 1),
              output::FormatFixed(summary_.p99, 1), output::FormatFixed(summary_.max, 1)});
    std::cout << "\n" << t.ToMarkdown();
    if (reopened_ > 0) {
      std::cout << "reopened " << reopened_ << " time(s); " << lost_
                << " frame(s) sent on the streams that ended went unanswered\n";
    }
  }

  absl::Status WriteJson(const std::vector<rpc::FrameInput>& inputs, double seconds) const {
    if (json_.empty()) return absl::OkStatus();
    nlohmann::ordered_json frames = nlohmann::ordered_json::array();
    for (const FrameRecord& r : records_) {
      if (r.sequence == 0) continue;
      frames.push_back(
          {{"sequence", r.sequence},
           {"frame", inputs[r.input].id},
           {"sent_ms", std::chrono::duration<double, std::milli>(r.sent - start_).count()},
           {"answered", r.answered},
           {"status", bench::StatusCodeName(r.status_code)},
           {"status_message", r.status_message},
           {"dropped", r.dropped},
           {"superseded_by", r.superseded_by},
           {"latency_ms", r.latency_ms},
           {"targets", r.targets},
           {"queue_ms", r.queue_ms},
           {"server_total_ms", r.server_total_ms}});
    }
    nlohmann::ordered_json j = {{"fps", fps_},
                                {"drop_policy", drop_policy_},
                                {"seconds", seconds},
                                {"frames_sent", counts_.sent},
                                {"answered", counts_.answered},
                                {"ok", counts_.ok},
                                {"dropped", counts_.dropped},
                                {"errors", counts_.errors},
                                {"unanswered", counts_.unanswered},
                                {"fps_out", counts_.fps_out},
                                {"reopened", reopened_},
                                {"latency_ms",
                                 {{"p50", summary_.p50},
                                  {"p90", summary_.p90},
                                  {"p99", summary_.p99},
                                  {"max", summary_.max}}},
                                {"frames", std::move(frames)}};
    return data::WriteFileAtomically(
        json_, j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  }

  // The summary table's counts, kept for --json.
  struct Counts {
    int64_t sent = 0, answered = 0, ok = 0, dropped = 0, errors = 0, unanswered = 0;
    double fps_out = 0;
  };

  double fps_ = 5, drain_s_ = 10;
  Counts counts_;
  std::string drop_policy_ = "latest", overlay_dir_, json_, inputs_description_;
  unsigned max_queued_ = 0;
  int count_ = 0, reopen_ = 3;
  bool quiet_ = false;
  InputFlags inputs_;
  GroundOptionFlags flags_;

  // What the watchdog found stalled (Watch).
  enum class Stall { kNone, kWrite, kAnswers, kClose };

  std::mutex mu_;
  std::condition_variable cv_;
  bool config_sent_ = false, ready_ = false, stop_ = false;
  bool writing_ = false, writer_done_ = false, closing_ = false, watch_stop_ = false;
  Clock::time_point last_progress_;
  Stall stalled_ = Stall::kNone;
  // Across streams: the first frame not yet sent, the reopens, and the frames sent on the
  // streams that ended and left unanswered.
  size_t next_frame_ = 0, lost_ = 0;
  Clock::time_point start_;  // when the first stream opened: the schedule's and sent_ms's zero
  int reopened_ = 0;
  std::vector<FrameRecord> records_;
  bench::Percentiles summary_;
};

}  // namespace

std::unique_ptr<Command> MakeStreamCommand() { return std::make_unique<StreamCommand>(); }

}  // namespace potamoi::client
