// The one place where absl::Status becomes grpc::Status (style §3, after Triton's
// GrpcStatusUtil::CodeToStatus). The canonical codes have the same numbers on both sides;
// the switch makes that explicit and sends anything unexpected to UNKNOWN.
#pragma once

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace potamoi::server {

grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace potamoi::server
