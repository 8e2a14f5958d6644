// An in-process GroundStream server on loopback that misbehaves on purpose, to test the
// client's bounds:
//   kBreakWithFramesPending  reads `break_after` frames without answering, then ends the
//                            stream with UNAVAILABLE;
//   kAnswerButNeverClose     answers every frame at once, but after the client half-closes
//                            holds the stream open until the client cancels;
//   kNeverAnswer             reads every frame, answers none, and holds the stream open
//                            after the half-close until the client cancels;
//   kAnswerTwice             answers every frame twice, then ends the stream with OK after
//                            the half-close;
//   kStopReading             reads the config and nothing more, holding the stream open
//                            until the client cancels (its writes back up);
//   kAnswerWithErrors        answers every frame with an INVALID_ARGUMENT status, then
//                            ends the stream with OK after the half-close;
//   kStrayBeforeAnswer       sends an INTERNAL message for sequence 0 (no frame's) before
//                            each answer, and one more after the half-close, then ends the
//                            stream with OK;
//   kAnswer                  behaves: answers every frame, ends the stream with OK after
//                            the half-close (the target a reopened stream moves on to).
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "grpcpp/grpcpp.h"
#include "potamoi/v1/grounding.grpc.pb.h"

namespace potamoi::client::testing {

class MisbehavingStreamServer {
 public:
  enum class Behaviour {
    kBreakWithFramesPending,
    kAnswerButNeverClose,
    kNeverAnswer,
    kAnswerTwice,
    kStopReading,
    kAnswerWithErrors,
    kStrayBeforeAnswer,
    kAnswer
  };

  explicit MisbehavingStreamServer(Behaviour behaviour, int break_after = 0)
      : service_(behaviour, break_after) {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
  }
  ~MisbehavingStreamServer() {
    service_.stopping = true;
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  }
  std::string target() const { return "127.0.0.1:" + std::to_string(port_); }
  int streams() const { return service_.streams.load(); }
  int frames() const { return service_.frames.load(); }

 private:
  struct Service final : v1::Grounding::Service {
    Service(Behaviour b, int n) : behaviour(b), break_after(n) {}
    grpc::Status GroundStream(
        grpc::ServerContext* ctx,
        grpc::ServerReaderWriter<v1::StreamResponse, v1::StreamRequest>* rw) override {
      ++streams;
      v1::StreamRequest request;
      int frames = 0;
      while (rw->Read(&request)) {
        if (behaviour == Behaviour::kStopReading) break;
        if (!request.has_frame()) continue;
        ++frames;
        ++this->frames;
        if (behaviour == Behaviour::kBreakWithFramesPending && frames == break_after) {
          return grpc::Status(grpc::StatusCode::UNAVAILABLE, "breaking the stream on purpose");
        }
        if (behaviour == Behaviour::kAnswerButNeverClose || behaviour == Behaviour::kAnswerTwice ||
            behaviour == Behaviour::kAnswer) {
          v1::StreamResponse answer;
          answer.set_sequence(request.frame().sequence());
          rw->Write(answer);
          if (behaviour == Behaviour::kAnswerTwice) rw->Write(answer);
        }
        if (behaviour == Behaviour::kStrayBeforeAnswer) {
          rw->Write(Stray());
          v1::StreamResponse answer;
          answer.set_sequence(request.frame().sequence());
          rw->Write(answer);
        }
        if (behaviour == Behaviour::kAnswerWithErrors) {
          v1::StreamResponse answer;
          answer.set_sequence(request.frame().sequence());
          answer.set_status_code(grpc::StatusCode::INVALID_ARGUMENT);
          answer.set_status_message("image: cannot decode (on purpose)");
          rw->Write(answer);
        }
      }
      if (behaviour == Behaviour::kStrayBeforeAnswer) {
        rw->Write(Stray());
        return grpc::Status::OK;
      }
      if (behaviour == Behaviour::kAnswerTwice || behaviour == Behaviour::kAnswerWithErrors ||
          behaviour == Behaviour::kAnswer) {
        return grpc::Status::OK;
      }
      while (!ctx->IsCancelled() && !stopping.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      return grpc::Status(grpc::StatusCode::CANCELLED, "held open until cancelled");
    }
    static v1::StreamResponse Stray() {
      v1::StreamResponse stray;
      stray.set_status_code(grpc::StatusCode::INTERNAL);
      stray.set_status_message("an answer to no frame (on purpose)");
      return stray;
    }
    const Behaviour behaviour;
    const int break_after;
    std::atomic<int> streams{0}, frames{0};
    std::atomic<bool> stopping{false};
  };

  Service service_;
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

}  // namespace potamoi::client::testing
