// Glue between API answers and client/output/overlay.h, shared by ground and stream.
#pragma once

#include <filesystem>

#include "absl/status/status.h"
#include "client/output/overlay.h"
#include "client/rpc/inputs.h"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::client {

// The overlay input for `response` on `input`'s frame (radar projected through the
// input's calibration when it has one). InvalidArgument for a malformed response mask.
absl::StatusOr<output::OverlayInput> MakeOverlayInput(const rpc::FrameInput& input,
                                                      const v1::GroundResponse& response);

// Decodes the frame, draws the answer and writes a PNG to `path`.
absl::Status WriteOverlay(const std::filesystem::path& path, const rpc::FrameInput& input,
                          const v1::GroundResponse& response);

}  // namespace potamoi::client
