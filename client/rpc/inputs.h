// Client inputs: a frame (image + radar + calibration) and a prompt, loaded from loose
// files or from a WaterVG-format dataset sample, and turned into API messages.
//
// Usage:
//   POTAMOI_CLIENT_ASSIGN_OR_RETURN(FrameInput in,
//       LoadFileInput("f.jpg", "f.csv", "f.txt", "the red boat"));
//   v1::GroundRequest req = BuildGroundRequest(in, options);
//
// Radar points go out as 6 floats each (x, y, z, comp_velocity, power, range), so the
// service gets the CSV's own range. Calibration goes out as K (the first three columns of
// the projection) and the 4x4 radar->camera extrinsic.
//
// Thread-safe: pure functions (the loaders only read files).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "data/dataset_io.h"
#include "data/sample.h"
#include "opencv2/core/mat.hpp"
#include "potamoi/v1/grounding.pb.h"

namespace potamoi::client::rpc {

struct FrameInput {
  std::string id;           // sample id, frame id or file stem (request_id)
  std::string image_bytes;  // encoded JPEG/PNG, sent as Image.encoded
  int image_width = 0, image_height = 0;
  std::vector<data::RadarPoint> radar;
  bool has_calibration = false;
  data::Calibration calibration;
  std::string prompt;
};

// Reads the image file as is (its size is read by decoding it once), and the optional
// radar CSV and calib txt (empty path = none). InvalidArgument when radar is given
// without a calibration or when the image does not decode; NotFound for a missing file.
absl::StatusOr<FrameInput> LoadFileInput(const std::filesystem::path& image,
                                         const std::filesystem::path& radar_csv,
                                         const std::filesystem::path& calib,
                                         const std::string& prompt);

// One dataset sample: its frame's files and its annotation's prompt. `annotation` (may be
// null) receives the annotation.
absl::StatusOr<FrameInput> LoadDatasetInput(const data::DatasetReader& reader,
                                            const std::string& sample_id,
                                            data::Annotation* annotation = nullptr);

// From an in-memory BGR image (the synthetic generator): JPEG-encodes it.
absl::StatusOr<FrameInput> MakeFrameInput(std::string id, const cv::Mat& bgr,
                                          std::vector<data::RadarPoint> radar,
                                          const data::Calibration& calib, std::string prompt,
                                          int jpeg_quality = 90);

void FillRadar(const std::vector<data::RadarPoint>& points, v1::RadarPoints* out);
void FillCalibration(const data::Calibration& calib, v1::Calibration* out);
v1::GroundRequest BuildGroundRequest(const FrameInput& input, const v1::GroundOptions& options);
// A stream frame from the input (its prompt goes in Frame.prompt only when `with_prompt`).
v1::Frame BuildFrame(const FrameInput& input, uint64_t sequence, int64_t capture_time_us,
                     bool with_prompt);

// Decodes the image bytes to BGR; InvalidArgument when they do not decode.
absl::StatusOr<cv::Mat> DecodeImage(const std::string& bytes);

}  // namespace potamoi::client::rpc
