// Builds and starts the gRPC server: listening port and credentials (insecure, TLS or
// mutual TLS), message size limits, keepalive policy, the standard health service
// (grpc.health.v1, NOT_SERVING until SetServing(true)) and server reflection.
//
//   auto server = StartGrpcServer(config, {&service});
//   SetServing(server->get(), true);             // model loaded and warmed up
//   ...
//   SetServing(server->get(), false);
//   (*server)->Shutdown(deadline);               // drain, then cancel what is left
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "grpcpp/server.h"
#include "server/config/server_config.h"

namespace potamoi::server {

struct StartedServer {
  std::unique_ptr<grpc::Server> server;
  int port = 0;  // the bound port (useful with "host:0")
};

// InvalidArgument / NotFound for unreadable TLS files, Unavailable when the address
// cannot be bound. Services must outlive the server.
absl::StatusOr<StartedServer> StartGrpcServer(const ServerConfig& config,
                                              const std::vector<grpc::Service*>& services);

// Sets the overall ("") and potamoi.v1.Grounding health status.
void SetServing(grpc::Server* server, bool serving);

// Reads a whole file (PEM); NotFound naming the flag when it cannot.
absl::StatusOr<std::string> ReadPemFile(const std::string& path, const char* flag);

}  // namespace potamoi::server
