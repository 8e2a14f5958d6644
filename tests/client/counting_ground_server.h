// An in-process Ground server on loopback that answers every call with an empty OK answer
// and counts the calls, so that a test can see which of several targets a client used.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "grpcpp/grpcpp.h"
#include "potamoi/v1/grounding.grpc.pb.h"

namespace potamoi::client::testing {

class CountingGroundServer {
 public:
  CountingGroundServer() {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
  }
  ~CountingGroundServer() {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  }
  std::string target() const { return "127.0.0.1:" + std::to_string(port_); }
  int calls() const { return service_.calls.load(); }

 private:
  struct Service final : v1::Grounding::Service {
    grpc::Status Ground(grpc::ServerContext*, const v1::GroundRequest*,
                        v1::GroundResponse*) override {
      ++calls;
      return grpc::Status::OK;
    }
    std::atomic<int> calls{0};
  };

  Service service_;
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

}  // namespace potamoi::client::testing
