// `potamoi-client info`: GetModelInfo as JSON.
#include <iostream>

#include "client/commands/command.h"
#include "client/internal/status_macros.h"
#include "client/rpc/response.h"

namespace potamoi::client {
namespace {

class InfoCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* cmd = app.add_subcommand("info", "describe the loaded model (GetModelInfo)");
    cmd->add_flag("--compact", compact_, "print the JSON on one line");
    return cmd;
  }

  absl::Status Run(const GlobalOptions& global) override {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<rpc::Connection> conn, Connect(global, 0));
    v1::ModelInfo info;
    POTAMOI_CLIENT_RETURN_IF_ERROR(FromGrpc(conn->GetModelInfo(&info), "GetModelInfo"));
    std::cout << rpc::MessageToJson(info, !compact_) << std::endl;
    return absl::OkStatus();
  }

 private:
  bool compact_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeInfoCommand() { return std::make_unique<InfoCommand>(); }

}  // namespace potamoi::client
