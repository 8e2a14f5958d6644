// Frames from the synthetic generator (tools/synth, target tools_synth) for bench and
// stream. synthetic_source.cc links the generator; synthetic_source_stub.cc stands in
// (Unimplemented) in builds without it.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "client/commands/input_source.h"
#include "client/rpc/inputs.h"

namespace potamoi::client::internal {

extern const bool kHaveSynthetic;

// flags.synthetic scenes of synth_width x synth_height from synth_seed, JPEG-encoded,
// each with its generated prompt (first sample of the scene).
absl::StatusOr<std::vector<rpc::FrameInput>> GenerateSynthetic(const InputFlags& flags);

}  // namespace potamoi::client::internal
