// `potamoi-client ground`: one Ground request from files or a dataset sample; prints the
// answer as JSON and optionally draws it (--overlay).
#include <chrono>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "client/commands/command.h"
#include "client/commands/overlay_util.h"
#include "client/internal/status_macros.h"
#include "client/output/overlay.h"
#include "client/rpc/inputs.h"
#include "client/rpc/response.h"
#include "data/dataset_io.h"

namespace potamoi::client {
namespace {

class GroundCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* cmd = app.add_subcommand("ground", "ground one prompt on one frame");
    cmd->add_option("--image", image_, "camera frame (JPEG or PNG)");
    cmd->add_option("--radar", radar_, "radar CSV, WaterScenes columns");
    cmd->add_option("--calib", calib_, "calibration txt, WaterScenes layout");
    cmd->add_option("--prompt", prompt_, "the prompt (default with --sample: the sample's)")
        ->check(kUtf8Text);
    cmd->add_option("--dataset", dataset_, "WaterVG-format dataset directory");
    cmd->add_option("--sample", sample_, "sample id in --dataset");
    cmd->add_option("--overlay", overlay_, "write the answer drawn on the frame to this PNG");
    cmd->add_flag("--compact", compact_, "print the JSON on one line");
    AddGroundOptionFlags(cmd, &flags_);
    cmd->footer(
        "Examples:\n"
        "  potamoi-client ground --image f.jpg --radar f.csv --calib f.txt \\\n"
        "      --prompt \"the boat on the left\" --overlay out.png\n"
        "  potamoi-client ground --dataset data/synth --sample 000003_0");
    return cmd;
  }

  absl::Status Run(const GlobalOptions& global) override {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput input, LoadInput());
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<rpc::Connection> conn, Connect(global, 0));
    const v1::GroundRequest request = rpc::BuildGroundRequest(input, ToGroundOptions(flags_));
    v1::GroundResponse response;
    int attempts = 0;
    const auto start = std::chrono::steady_clock::now();
    grpc::Status s = conn->Ground(request, &response, &attempts);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!s.ok()) {
      return FromGrpc(s, absl::StrCat("Ground (", attempts, " attempt(s))"));
    }
    std::cout << rpc::MessageToJson(response, !compact_) << std::endl;
    if (global.verbose) {
      std::cerr << "ground: " << response.targets_size() << " target(s) in " << ms << " ms, "
                << attempts << " attempt(s)\n";
    }
    if (!overlay_.empty()) {
      POTAMOI_CLIENT_RETURN_IF_ERROR(WriteOverlay(overlay_, input, response));
    }
    return absl::OkStatus();
  }

 private:
  absl::StatusOr<rpc::FrameInput> LoadInput() {
    if (!dataset_.empty() || !sample_.empty()) {
      if (dataset_.empty() || sample_.empty()) {
        return UsageError("--dataset and --sample go together");
      }
      if (!image_.empty()) return UsageError("give --image or --sample, not both");
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::DatasetReader reader,
                                      data::DatasetReader::Open(dataset_));
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in, rpc::LoadDatasetInput(reader, sample_));
      if (!prompt_.empty()) in.prompt = prompt_;
      return in;
    }
    if (image_.empty()) return UsageError("give --image or --dataset/--sample");
    if (prompt_.empty()) return UsageError("--prompt is required with --image");
    if (!radar_.empty() && calib_.empty()) return UsageError("--radar needs --calib");
    return rpc::LoadFileInput(image_, radar_, calib_, prompt_);
  }

  std::string image_, radar_, calib_, prompt_, dataset_, sample_, overlay_;
  bool compact_ = false;
  GroundOptionFlags flags_;
};

}  // namespace

std::unique_ptr<Command> MakeGroundCommand() { return std::make_unique<GroundCommand>(); }

}  // namespace potamoi::client
