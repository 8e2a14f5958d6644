// DatasetWriter (dataset_io.h).
#include <system_error>

#include "data/annotation_json.h"
#include "data/calibration.h"
#include "data/dataset_io.h"
#include "data/file_io.h"
#include "data/image_read.h"
#include "data/internal/layout.h"
#include "data/internal/status_macros.h"
#include "data/internal/text.h"
#include "data/radar_csv.h"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"

namespace potamoi::data {
namespace {

absl::Status CheckFrameId(std::string_view frame_id) {
  if (!IsValidId(frame_id)) {
    return absl::InvalidArgumentError(internal::Cat("frame id '", frame_id, "' is not ", kIdRule));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<DatasetWriter> DatasetWriter::Create(const std::filesystem::path& root,
                                                    const DatasetInfo& info) {
  if (info.format != kDatasetFormat) {
    return absl::InvalidArgumentError(internal::Cat("DatasetInfo.format: expected '",
                                                    kDatasetFormat, "', got '", info.format, "'"));
  }
  for (std::string_view dir : internal::kSubdirs) {
    std::error_code ec;
    std::filesystem::create_directories(root / dir, ec);
    if (ec) {
      return absl::InternalError(
          internal::Cat((root / dir).string(), ": cannot create directory: ", ec.message()));
    }
  }
  POTAMOI_DATA_RETURN_IF_ERROR(
      WriteFileAtomically(root / internal::kInfoFile, SerializeDatasetInfo(info)));
  return DatasetWriter(root, info);
}

absl::Status DatasetWriter::CheckOpen() const {
  if (finished_) return absl::FailedPreconditionError("DatasetWriter: already finished");
  return absl::OkStatus();
}

absl::Status DatasetWriter::WriteFrame(std::string_view frame_id, const cv::Mat& bgr_image,
                                       int jpeg_quality, const std::vector<RadarPoint>& radar,
                                       const Calibration& calib) {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckOpen());
  POTAMOI_DATA_RETURN_IF_ERROR(CheckFrameId(frame_id));
  if (bgr_image.empty() || bgr_image.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        internal::Cat("frame '", frame_id, "': expected a non-empty CV_8UC3 BGR image, got type ",
                      bgr_image.type(), " size ", bgr_image.cols, "x", bgr_image.rows));
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    return absl::InvalidArgumentError(internal::Cat(
        "frame '", frame_id, "': jpeg_quality must be in [1, 100], got ", jpeg_quality));
  }
  std::vector<uchar> jpeg;
  try {
    const std::vector<int> params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
    if (!cv::imencode(".jpg", bgr_image, jpeg, params)) {
      return absl::InternalError(internal::Cat("frame '", frame_id, "': JPEG encoding failed"));
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(internal::Cat("frame '", frame_id, "': JPEG encoding: ", e.what()));
  }
  return WriteFrameFiles(frame_id,
                         std::string_view(reinterpret_cast<const char*>(jpeg.data()), jpeg.size()),
                         bgr_image.rows, bgr_image.cols, radar, calib);
}

absl::Status DatasetWriter::WriteFrameJpeg(std::string_view frame_id, std::string_view jpeg_bytes,
                                           const std::vector<RadarPoint>& radar,
                                           const Calibration& calib) {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckOpen());
  POTAMOI_DATA_RETURN_IF_ERROR(CheckFrameId(frame_id));
  cv::Mat decoded;
  try {
    const cv::Mat buf(1, static_cast<int>(jpeg_bytes.size()), CV_8UC1,
                      const_cast<char*>(jpeg_bytes.data()));
    decoded = cv::imdecode(buf, kImageReadFlags);
  } catch (const cv::Exception& e) {
    decoded.release();
  }
  if (decoded.empty()) {
    return absl::InvalidArgumentError(
        internal::Cat("frame '", frame_id, "': image bytes do not decode as JPEG"));
  }
  return WriteFrameFiles(frame_id, jpeg_bytes, decoded.rows, decoded.cols, radar, calib);
}

absl::Status DatasetWriter::WriteFrameFiles(std::string_view frame_id, std::string_view jpeg_bytes,
                                            int height, int width,
                                            const std::vector<RadarPoint>& radar,
                                            const Calibration& calib) {
  if (frame_sizes_.find(frame_id) != frame_sizes_.end()) {
    return absl::AlreadyExistsError(internal::Cat("frame '", frame_id, "' already written"));
  }
  POTAMOI_DATA_RETURN_IF_ERROR(
      WriteFileAtomically(internal::ImageFile(root_, frame_id), jpeg_bytes));
  POTAMOI_DATA_RETURN_IF_ERROR(WriteRadarCsv(internal::RadarFile(root_, frame_id), radar));
  POTAMOI_DATA_RETURN_IF_ERROR(WriteCalibrationFile(internal::CalibFile(root_, frame_id), calib));
  frame_sizes_.emplace(std::string(frame_id), std::make_pair(height, width));
  return absl::OkStatus();
}

absl::Status DatasetWriter::WriteSample(const Annotation& annotation) {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckOpen());
  if (absl::Status s = ValidateAnnotation(annotation); !s.ok()) {
    return absl::InvalidArgumentError(internal::Cat("sample '", annotation.id, "': ", s.message()));
  }
  if (sample_frames_.find(annotation.id) != sample_frames_.end()) {
    return absl::AlreadyExistsError(internal::Cat("sample '", annotation.id, "' already written"));
  }
  if (auto it = frame_sizes_.find(annotation.frame); it != frame_sizes_.end()) {
    const auto [h, w] = it->second;
    if (h != annotation.image_height || w != annotation.image_width) {
      return absl::InvalidArgumentError(
          internal::Cat("sample '", annotation.id, "': image_size [", annotation.image_height, ", ",
                        annotation.image_width, "] differs from frame '", annotation.frame, "' [",
                        h, ", ", w, "]"));
    }
  }
  POTAMOI_DATA_ASSIGN_OR_RETURN(std::string text, SerializeAnnotation(annotation));
  POTAMOI_DATA_RETURN_IF_ERROR(
      WriteFileAtomically(internal::AnnotationFile(root_, annotation.id), text));
  sample_frames_.emplace(annotation.id, annotation.frame);
  split_ids_[static_cast<int>(annotation.split)].insert(annotation.id);
  return absl::OkStatus();
}

absl::Status DatasetWriter::Finish() {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckOpen());
  for (const auto& [id, frame] : sample_frames_) {
    if (frame_sizes_.find(frame) == frame_sizes_.end()) {
      return absl::FailedPreconditionError(
          internal::Cat("sample '", id, "': frame '", frame, "' was not written"));
    }
  }
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
    std::string text;
    for (const std::string& id : split_ids_[static_cast<int>(split)]) {
      internal::Append(&text, id, "\n");
    }
    POTAMOI_DATA_RETURN_IF_ERROR(
        WriteFileAtomically(internal::SplitFile(root_, Name(split)), text));
  }
  DatasetInfo info = info_;
  info.num_samples = num_samples();
  POTAMOI_DATA_RETURN_IF_ERROR(
      WriteFileAtomically(root_ / internal::kInfoFile, SerializeDatasetInfo(info)));
  finished_ = true;
  return absl::OkStatus();
}

}  // namespace potamoi::data
