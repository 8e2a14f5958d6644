// The client's subcommands. Each one registers its CLI11 subcommand and flags (bound to
// its own members) and runs with the global connection options once parsing is done.
//
// Usage (client/main.cc):
//   std::vector<std::unique_ptr<Command>> commands;  // MakeGroundCommand(), ..., MakeInfoCommand()
//   for (auto& c : commands) c->Register(app);
//   ... app.parse(argc, argv); the selected command's Run(global) ...
//
// Run returns OK or the first error; the message is printed by main. Commands write their
// results to stdout and diagnostics to stderr.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "client/rpc/connection.h"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::client {

struct GlobalOptions {
  rpc::ConnectionOptions connection;
  int wait_ready_ms = 0;  // > 0: wait this long for every target to serve before the command
  bool verbose = false;
};

class Command {
 public:
  virtual ~Command() = default;
  // Adds the subcommand to `app` and returns it.
  virtual CLI::App* Register(CLI::App& app) = 0;
  virtual absl::Status Run(const GlobalOptions& global) = 0;
};

std::unique_ptr<Command> MakeGroundCommand();
std::unique_ptr<Command> MakeStreamCommand();
std::unique_ptr<Command> MakeBenchCommand();
std::unique_ptr<Command> MakeEvalCommand();
std::unique_ptr<Command> MakeInfoCommand();

// GroundOptions flags shared by the subcommands that send requests.
struct GroundOptionFlags {
  float score_threshold = 0;  // 0: the model's
  unsigned max_targets = 0;
  std::string mask_output = "union";  // none | union | per-target
  std::string radar_region = "box";   // box | mask
  std::string radar_check = "on";     // on | off
  std::string position_check = "on";  // on | off
  std::string color_check = "on";     // on | off
  std::string count_check = "on";     // on | off
  std::string nested = "on";          // on | off: the nested-box suppression
  float mask_threshold = 0;           // 0: the model's
  float nms_iou = 0;
};
void AddGroundOptionFlags(CLI::App* app, GroundOptionFlags* flags);
// A --prompt option's check: proto3 strings must be UTF-8, and gRPC would refuse to
// serialise the request without saying why.
extern const CLI::Validator kUtf8Text;
// A float option's first check: CLI11's Range and PositiveNumber let NaN through (every
// comparison with it is false).
extern const CLI::Validator kFiniteNumber;
v1::GroundOptions ToGroundOptions(const GroundOptionFlags& flags);

// Connects and, with `wait_ms` > 0, waits for the channels (Unavailable when they do not
// come up in time); with global.wait_ready_ms > 0, then waits until every target serves
// the model (rpc::Connection::WaitUntilServing).
absl::StatusOr<std::unique_ptr<rpc::Connection>> Connect(const GlobalOptions& global, int wait_ms);

// A flag combination or value that parsing could not catch (e.g. two input sources):
// InvalidArgument marked so that main exits 2 with the usage hint, as CLI11's own
// errors do, rather than 1 like a failed call.
absl::Status UsageError(const std::string& message);
bool IsUsageError(const absl::Status& s);

// grpc::Status -> absl::Status with the same code and "<what>: <message>".
absl::Status FromGrpc(const grpc::Status& s, const std::string& what);

}  // namespace potamoi::client
