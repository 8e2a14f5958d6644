// potamoi.v1 messages <-> engine types, and the request checks that are cheap enough to
// run on the gRPC thread before any queueing. Messages say which field is wrong and show
// expected vs. got, e.g. "image.raw.pixels: expected 640 * 480 * 3 = 921600 bytes, got 1000".
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "engine/api/engine.h"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::server {

struct InputLimits {
  int64_t max_image_pixels = 40'000'000;
  size_t max_prompt_chars = 4096;
  size_t max_radar_points = 65'536;
};

// The engine's view of a request. `input.image.bytes` borrows from the proto Image it was
// built from (which must outlive Prepare); the radar points are owned here.
struct EngineInput {
  std::vector<engine::RadarPoint> points;
  engine::GroundInput input;
  EngineInput() = default;
  EngineInput(const EngineInput&) = delete;  // input.points points into `points`
  EngineInput& operator=(const EngineInput&) = delete;
};

// Validates and converts. InvalidArgument naming the field for: no image, empty encoded
// bytes, encoded bytes without a PNG/JPEG signature or a readable header, raw image with
// zero or mismatched size or unspecified format, more pixels than allowed (for encoded
// bytes, as their header declares), radar floats not a multiple of 5 (6 with has_range),
// non-finite calibration, calibration of the wrong size when radar points are given, an
// empty or over-long prompt. Messages name the prompt and calibration as the caller's
// message spells them (`prompt_field`, `calibration_field`: a stream's are in its config).
absl::Status ToEngineInput(const v1::Image& image, const v1::RadarPoints& radar,
                           const v1::Calibration& calibration, const std::string& prompt,
                           const InputLimits& limits, EngineInput* out,
                           const std::string& prompt_field = "prompt",
                           const std::string& calibration_field = "calibration");

// A prompt with some text left after the model's text normalisation (not only spaces,
// control or combining characters) and at most max_prompt_chars characters.
// InvalidArgument naming `field` (e.g. "prompt") otherwise.
absl::Status CheckPrompt(const std::string& prompt, const std::string& field,
                         const InputLimits& limits);

// A client's request_id / stream_id: empty (the server makes one) or up to 128 printable
// ASCII characters without spaces, so that it stays one token in the logs.
// InvalidArgument naming `field` otherwise.
absl::Status CheckClientId(const std::string& id, const std::string& field);

// A calibration that is either empty or complete: 9 finite intrinsics and 16 finite
// radar_to_camera values. InvalidArgument naming `field` (e.g. "calibration") otherwise.
absl::Status CheckCalibration(const v1::Calibration& calibration, const std::string& field);

// The most targets one answer may ask for: the engine's pool of checked candidates (as
// detectors' max_det). More would let one request keep every anchor's box through NMS and
// encode a mask for each, seconds and gigabytes that the input limits exist to prevent.
inline constexpr uint32_t kMaxTargetsPerAnswer = 300;

// Defaults for zero fields (the model's score, NMS IoU and mask thresholds, 100 targets,
// union mask).
// InvalidArgument for thresholds outside [0, 1] and max_targets over kMaxTargetsPerAnswer.
absl::StatusOr<engine::RunOptions> ToRunOptions(const v1::GroundOptions& options);

// Number of UTF-8 code points (invalid bytes count one each).
size_t Utf8Length(const std::string& text);

struct ResponseTimings {
  double queue_ms = 0, preprocess_ms = 0, inference_ms = 0, postprocess_ms = 0, total_ms = 0;
  int batch_size = 0;
};

// InternalError (and `response` cleared) when building it throws, e.g. out of memory.
absl::Status FillResponse(const engine::GroundOutput& output, const ResponseTimings& timings,
                          double energy_joules, const std::string& model_version,
                          const std::string& request_id, v1::GroundResponse* response);

void FillModelInfo(const engine::ModelInfo& info, int max_batch_size, v1::ModelInfo* out);

}  // namespace potamoi::server
