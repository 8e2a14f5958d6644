#include "client/rpc/inputs.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"
#include "data/calibration.h"
#include "data/file_io.h"
#include "data/image_header.h"
#include "data/image_read.h"
#include "data/radar_csv.h"
#include "opencv2/imgcodecs.hpp"

namespace potamoi::client::rpc {

absl::StatusOr<cv::Mat> DecodeImage(const std::string& bytes) {
  // OpenCV asserts (an exception, not a status) on an empty buffer.
  if (bytes.empty()) return absl::InvalidArgumentError("empty file, not a JPEG or PNG image");
  std::vector<uint8_t> buf(bytes.begin(), bytes.end());
  cv::Mat img = cv::imdecode(buf, data::kImageReadFlags);
  if (img.empty()) return absl::InvalidArgumentError("image does not decode (JPEG or PNG)");
  return img;
}

absl::StatusOr<FrameInput> LoadFileInput(const std::filesystem::path& image,
                                         const std::filesystem::path& radar_csv,
                                         const std::filesystem::path& calib,
                                         const std::string& prompt) {
  FrameInput in;
  in.id = image.stem().string();
  in.prompt = prompt;
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(in.image_bytes, data::ReadFile(image));
  // The header's size, not a decode: the server checks the pixels (and the limit on them).
  if (in.image_bytes.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(image.string(), ": empty file, not a JPEG or PNG image"));
  }
  if (absl::Status s = data::ReadImageHeaderSize(in.image_bytes, &in.image_width, &in.image_height);
      !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(image.string(), ": ", s.message()));
  }
  if (!radar_csv.empty()) {
    if (calib.empty()) return absl::InvalidArgumentError("--radar needs --calib");
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(in.radar, data::ReadRadarCsv(radar_csv));
  }
  if (!calib.empty()) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(in.calibration, data::ReadCalibrationFile(calib));
    in.has_calibration = true;
  }
  return in;
}

absl::StatusOr<FrameInput> LoadDatasetInput(const data::DatasetReader& reader,
                                            const std::string& sample_id,
                                            data::Annotation* annotation) {
  data::SampleParts parts;
  parts.image = false;
  parts.image_bytes = true;
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::Sample s, reader.ReadSample(sample_id, parts));
  FrameInput in;
  in.id = s.annotation.id;
  in.prompt = s.annotation.prompt;
  in.image_bytes = std::move(s.image_bytes);
  in.image_width = s.annotation.image_width;
  in.image_height = s.annotation.image_height;
  in.radar = std::move(s.radar);
  in.calibration = s.calibration;
  in.has_calibration = true;
  if (annotation != nullptr) *annotation = std::move(s.annotation);
  return in;
}

absl::StatusOr<FrameInput> MakeFrameInput(std::string id, const cv::Mat& bgr,
                                          std::vector<data::RadarPoint> radar,
                                          const data::Calibration& calib, std::string prompt,
                                          int jpeg_quality) {
  std::vector<uint8_t> buf;
  if (bgr.empty() || !cv::imencode(".jpg", bgr, buf, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality})) {
    return absl::InvalidArgumentError(absl::StrCat("frame '", id, "': cannot JPEG-encode"));
  }
  FrameInput in;
  in.id = std::move(id);
  in.image_bytes.assign(buf.begin(), buf.end());
  in.image_width = bgr.cols;
  in.image_height = bgr.rows;
  in.radar = std::move(radar);
  in.calibration = calib;
  in.has_calibration = true;
  in.prompt = std::move(prompt);
  return in;
}

void FillRadar(const std::vector<data::RadarPoint>& points, v1::RadarPoints* out) {
  out->Clear();
  if (points.empty()) return;
  out->set_has_range(true);
  auto* packed = out->mutable_packed();
  packed->Reserve(static_cast<int>(points.size() * 6));
  for (const data::RadarPoint& p : points) {
    for (float v : {p.x, p.y, p.z, p.comp_velocity, p.power, p.range}) packed->Add(v);
  }
}

void FillCalibration(const data::Calibration& calib, v1::Calibration* out) {
  out->Clear();
  for (double v : data::CameraMatrix(calib)) out->add_intrinsics(v);
  for (double v : data::RadarToCameraForCameraMatrix(calib)) out->add_radar_to_camera(v);
}

// The server takes up to 128 printable ASCII characters without spaces as a request id
// (docs/api.md); a file name may hold others, which become '_'.
static std::string RequestIdFor(const std::string& input_id) {
  std::string id = input_id.substr(0, 128);
  for (char& c : id) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x21 || u > 0x7E) c = '_';
  }
  return id;
}

v1::GroundRequest BuildGroundRequest(const FrameInput& input, const v1::GroundOptions& options) {
  v1::GroundRequest req;
  req.mutable_image()->set_encoded(input.image_bytes);
  FillRadar(input.radar, req.mutable_radar());
  if (input.has_calibration) FillCalibration(input.calibration, req.mutable_calibration());
  req.set_prompt(input.prompt);
  *req.mutable_options() = options;
  req.set_request_id(RequestIdFor(input.id));
  return req;
}

v1::Frame BuildFrame(const FrameInput& input, uint64_t sequence, int64_t capture_time_us,
                     bool with_prompt) {
  v1::Frame f;
  f.set_sequence(sequence);
  f.mutable_image()->set_encoded(input.image_bytes);
  FillRadar(input.radar, f.mutable_radar());
  f.set_capture_time_us(capture_time_us);
  if (with_prompt) f.set_prompt(input.prompt);
  return f;
}

}  // namespace potamoi::client::rpc
