// Turning API answers into client-side values: masks, predictions for eval, JSON text.
//
// Thread-safe: pure functions.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "client/eval/predictions.h"
#include "data/rle.h"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::client::rpc {

// The compressed-string RLE as a data::RleMask. An unset mask (0x0, no counts) is an empty
// RleMask; InvalidArgument when the counts do not decode or do not sum to height * width.
absl::StatusOr<data::RleMask> MaskFromProto(const v1::RleMask& mask);

// The prediction record written by `eval --predictions` (union mask included).
absl::StatusOr<eval::Prediction> ToPrediction(const std::string& id,
                                              const v1::GroundResponse& response);

// proto3 JSON of any message (field names as in the .proto, defaults included), indented
// by two spaces when `pretty`.
std::string MessageToJson(const google::protobuf::Message& message, bool pretty = true);

}  // namespace potamoi::client::rpc
