// Connections to one or more Grounding servers: channel credentials (plaintext or TLS),
// the bearer token, client-side round-robin over several targets, deadlines, and retries
// with bounded exponential backoff on UNAVAILABLE.
//
// Usage:
//   ConnectionOptions o;
//   o.targets = {"127.0.0.1:50051", "127.0.0.1:50052"};
//   POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<Connection> c, Connection::Create(o));
//   potamoi::v1::GroundResponse resp;
//   grpc::Status s = c->Ground(request, &resp);   // retried, round-robin, with deadline
//
// Round-robin: with several --target values, each call goes to the next target in turn
// (one channel per target), and a retry goes to the next target as well. A single target
// such as "dns:///host:port" gets gRPC's own round_robin policy over every address the
// name resolves to.
//
// Thread-safety: Connection is thread-safe (channels and stubs are; the round-robin
// counter is atomic). ConfigureContext may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "potamoi/v1/grounding.grpc.pb.h"

namespace potamoi::client::rpc {

struct RetryOptions {
  int max_attempts = 4;  // 1 = no retries
  int initial_backoff_ms = 50;
  int max_backoff_ms = 2000;
  double multiplier = 2.0;
  double jitter = 0.2;  // each delay is scaled by a random factor in [1 - j, 1 + j]
};

struct ConnectionOptions {
  std::vector<std::string> targets = {"127.0.0.1:50051"};
  bool tls = false;
  std::string ca_path;    // PEM roots; system roots when empty
  std::string cert_path;  // PEM client certificate (mutual TLS), with key_path
  std::string key_path;
  std::string tls_server_name;  // overrides the name checked against the certificate
  std::string token;            // sent as "authorization: Bearer <token>" when non-empty
  std::string token_file;       // or read from this file (one line) by Create
  // Whole call, retries included; 0 = none. Finite by default: a server that accepts a
  // call and never answers must not hold a script forever.
  int deadline_ms = 30000;
  int connect_timeout_ms = 5000;
  int max_message_bytes = 64 << 20;
  RetryOptions retry;
};

// Delay before retry number `retry` (1-based): initial * multiplier^(retry-1), capped at
// max_backoff_ms, then jittered with `unit_random` in [0, 1). Pure; for tests and callers.
std::chrono::milliseconds BackoffDelay(const RetryOptions& o, int retry, double unit_random);

// BackoffDelay with unit_random drawn from a per-thread generator: what callers that retry
// (the unary calls here, a reopened stream) wait.
std::chrono::milliseconds RandomBackoffDelay(const RetryOptions& o, int retry);

class Connection {
 public:
  // InvalidArgument for no targets or an unreadable TLS file.
  static absl::StatusOr<std::unique_ptr<Connection>> Create(const ConnectionOptions& options);

  const ConnectionOptions& options() const { return options_; }
  size_t num_targets() const { return stubs_.size(); }

  // The next stub in round-robin order, and its index.
  v1::Grounding::Stub* NextStub(size_t* index = nullptr);
  v1::Grounding::Stub* stub(size_t index) { return stubs_[index].get(); }

  // Adds the token metadata and, when deadline_ms > 0 and `deadline` is not given, a
  // deadline of deadline_ms from now.
  void ConfigureContext(grpc::ClientContext* ctx) const;
  void ConfigureContext(grpc::ClientContext* ctx,
                        std::chrono::system_clock::time_point deadline) const;

  // Unary calls with retries on UNAVAILABLE (bounded by max_attempts and the deadline).
  // `attempts`, when given, receives the number of attempts made.
  grpc::Status Ground(const v1::GroundRequest& request, v1::GroundResponse* response,
                      int* attempts = nullptr);
  grpc::Status GetModelInfo(v1::ModelInfo* info, int* attempts = nullptr);

  // Waits until every channel is connected or `timeout` passes; false when one is not.
  bool WaitForReady(std::chrono::milliseconds timeout);

  // Waits until every target answers GetModelInfo: listening, model loaded and warmed up
  // (the daemon answers FAILED_PRECONDITION before), credentials accepted. UNAVAILABLE,
  // FAILED_PRECONDITION and a poll's own deadline are waited out; any other error (e.g.
  // UNAUTHENTICATED) is returned at once. Unavailable when `timeout` passes first.
  absl::Status WaitUntilServing(std::chrono::milliseconds timeout);

 private:
  explicit Connection(ConnectionOptions options) : options_(std::move(options)) {}

  ConnectionOptions options_;
  std::vector<std::shared_ptr<grpc::Channel>> channels_;
  std::vector<std::unique_ptr<v1::Grounding::Stub>> stubs_;
  std::atomic<uint64_t> next_{0};
};

}  // namespace potamoi::client::rpc
