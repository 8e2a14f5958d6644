// Stand-in for builds without tools_synth: --synthetic reports Unimplemented.
#include "client/commands/synthetic_source.h"

namespace potamoi::client::internal {

const bool kHaveSynthetic = false;

absl::StatusOr<std::vector<rpc::FrameInput>> GenerateSynthetic(const InputFlags&) {
  return absl::UnimplementedError(
      "this potamoi-client was built without the synthetic generator (tools_synth); "
      "use --dataset instead");
}

}  // namespace potamoi::client::internal
