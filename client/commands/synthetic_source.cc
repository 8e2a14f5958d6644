// Frames made on the fly by the synthetic generator (tools/synth/generator.h).
#include "client/commands/synthetic_source.h"

#include "client/commands/command.h"
#include "client/internal/status_macros.h"
#include "tools/synth/generator.h"

namespace potamoi::client::internal {

const bool kHaveSynthetic = true;

absl::StatusOr<std::vector<rpc::FrameInput>> GenerateSynthetic(const InputFlags& flags) {
  synth::SynthOptions opt;
  opt.seed = flags.synth_seed;
  opt.width = flags.synth_width;
  opt.height = flags.synth_height;
  if (opt.width < 16 || opt.height < 16 || opt.width > 8192 || opt.height > 8192) {
    return UsageError("--synth-width/--synth-height must be in [16, 8192]");
  }
  std::vector<rpc::FrameInput> out;
  for (int i = 0; i < flags.synthetic; ++i) {
    synth::Scene scene = synth::GenerateScene(opt, static_cast<uint64_t>(i));
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(
        rpc::FrameInput in,
        rpc::MakeFrameInput(scene.annotation.id, scene.image, std::move(scene.radar),
                            scene.calibration, scene.annotation.prompt));
    out.push_back(std::move(in));
  }
  return out;
}

}  // namespace potamoi::client::internal
