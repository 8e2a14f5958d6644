// DatasetReader (dataset_io.h).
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

absl::Status CheckId(std::string_view what, std::string_view id) {
  if (!IsValidId(id)) {
    return absl::InvalidArgumentError(internal::Cat(what, " id '", id, "' is not ", kIdRule));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::string>> ReadSplit(const std::filesystem::path& path) {
  absl::StatusOr<std::string> text = ReadFile(path);
  if (absl::IsNotFound(text.status())) return std::vector<std::string>{};
  if (!text.ok()) return text.status();
  std::vector<std::string> ids;
  int line_no = 0;
  for (std::string_view line : internal::Split(*text, '\n')) {
    ++line_no;
    line = internal::Strip(line);
    if (line.empty()) continue;
    if (!IsValidId(line)) {
      return absl::InvalidArgumentError(
          internal::Cat(path.string(), ":", line_no, ": id '", line, "' is not ", kIdRule));
    }
    ids.emplace_back(line);
  }
  return ids;
}

}  // namespace

absl::StatusOr<DatasetReader> DatasetReader::Open(const std::filesystem::path& root) {
  absl::StatusOr<std::string> text = ReadFile(root / internal::kInfoFile);
  if (absl::IsNotFound(text.status())) {
    return absl::NotFoundError(
        internal::Cat(root.string(), ": not a dataset (no ", internal::kInfoFile, ")"));
  }
  if (!text.ok()) return text.status();
  absl::StatusOr<DatasetInfo> info = ParseDatasetInfo(*text);
  if (!info.ok()) {
    return absl::InvalidArgumentError(internal::Cat(root.string(), "/", info.status().message()));
  }
  DatasetReader reader(root, *std::move(info));
  for (Split split : {Split::kTrain, Split::kVal, Split::kTest}) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(reader.ids_[static_cast<int>(split)],
                                  ReadSplit(internal::SplitFile(root, Name(split))));
  }
  return reader;
}

const std::vector<std::string>& DatasetReader::ids(Split split) const {
  return ids_[static_cast<int>(split)];
}

std::filesystem::path DatasetReader::ImagePath(std::string_view frame) const {
  return internal::ImageFile(root_, frame);
}
std::filesystem::path DatasetReader::RadarPath(std::string_view frame) const {
  return internal::RadarFile(root_, frame);
}
std::filesystem::path DatasetReader::CalibrationPath(std::string_view frame) const {
  return internal::CalibFile(root_, frame);
}
std::filesystem::path DatasetReader::AnnotationPath(std::string_view id) const {
  return internal::AnnotationFile(root_, id);
}

absl::StatusOr<Annotation> DatasetReader::ReadAnnotation(std::string_view id) const {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckId("sample", id));
  const std::filesystem::path path = AnnotationPath(id);
  POTAMOI_DATA_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  absl::StatusOr<Annotation> a = ParseAnnotation(text);
  if (!a.ok()) {
    return absl::Status(a.status().code(),
                        internal::Cat(path.string(), ": ", a.status().message()));
  }
  if (a->id != id) {
    return absl::InvalidArgumentError(internal::Cat(path.string(), ": id: expected '", id,
                                                    "' (the file name), got '", a->id, "'"));
  }
  return a;
}

absl::StatusOr<std::string> DatasetReader::ReadImageBytes(std::string_view frame) const {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckId("frame", frame));
  return ReadFile(ImagePath(frame));
}

absl::StatusOr<cv::Mat> DatasetReader::ReadImage(std::string_view frame) const {
  POTAMOI_DATA_ASSIGN_OR_RETURN(std::string bytes, ReadImageBytes(frame));
  cv::Mat image;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data());
    image = cv::imdecode(buf, kImageReadFlags);
  } catch (const cv::Exception& e) {
    image.release();
  }
  if (image.empty()) {
    return absl::InvalidArgumentError(
        internal::Cat(ImagePath(frame).string(), ": does not decode as an image"));
  }
  return image;
}

absl::StatusOr<std::vector<RadarPoint>> DatasetReader::ReadRadar(std::string_view frame) const {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckId("frame", frame));
  return ReadRadarCsv(RadarPath(frame));
}

absl::StatusOr<Calibration> DatasetReader::ReadCalibration(std::string_view frame) const {
  POTAMOI_DATA_RETURN_IF_ERROR(CheckId("frame", frame));
  return ReadCalibrationFile(CalibrationPath(frame));
}

absl::StatusOr<Sample> DatasetReader::ReadSample(std::string_view id,
                                                 const SampleParts& parts) const {
  Sample s;
  POTAMOI_DATA_ASSIGN_OR_RETURN(s.annotation, ReadAnnotation(id));
  const std::string& frame = s.annotation.frame;
  if (parts.image_bytes) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(s.image_bytes, ReadImageBytes(frame));
  }
  if (parts.image) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(s.image, ReadImage(frame));
    if (s.image.rows != s.annotation.image_height || s.image.cols != s.annotation.image_width) {
      return absl::InvalidArgumentError(
          internal::Cat(ImagePath(frame).string(), ": image is ", s.image.rows, "x", s.image.cols,
                        " (rows x cols) but sample '", id, "' has image_size [",
                        s.annotation.image_height, ", ", s.annotation.image_width, "]"));
    }
  }
  if (parts.radar) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(s.radar, ReadRadar(frame));
  }
  if (parts.calibration) {
    POTAMOI_DATA_ASSIGN_OR_RETURN(s.calibration, ReadCalibration(frame));
  }
  return s;
}

}  // namespace potamoi::data
