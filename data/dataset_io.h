// Reads and writes WaterVG-format datasets on disk (layout in docs/dataset.md):
//   ROOT/dataset.json, image/<frame>.jpg, radar/<frame>.csv, calib/<frame>.txt,
//   annotations/<id>.json, splits/{train,val,test}.txt
//
// Writing:
//   POTAMOI_ASSIGN_OR_RETURN(DatasetWriter w, DatasetWriter::Create(root, info));
//   w.WriteFrame("000001", bgr, /*jpeg_quality=*/95, radar_points, calib);
//   w.WriteSample(annotation);            // annotation.frame == "000001"
//   w.Finish();                           // splits/*.txt and final dataset.json
// Reading:
//   POTAMOI_ASSIGN_OR_RETURN(DatasetReader r, DatasetReader::Open(root));
//   for (const std::string& id : r.ids(Split::kVal)) {
//     POTAMOI_ASSIGN_OR_RETURN(Sample s, r.ReadSample(id));
//     ...
//   }
//
// Output is deterministic: the same calls with the same inputs give byte-identical files
// (fixed JSON key order, shortest exact float text, libjpeg's deterministic encoder, sorted
// split files). Files are written to a temporary name and renamed into place.
//
// Both classes are thread-compatible: DatasetReader's const methods keep no mutable state
// and may run concurrently; DatasetWriter needs external synchronisation.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "data/sample.h"
#include "opencv2/core/mat.hpp"

namespace potamoi::data {

// "watervg-1": the only dataset.json format readers accept.
inline constexpr std::string_view kDatasetFormat = "watervg-1";

// dataset.json text (fixed key order, trailing newline) and its parser. Only `format` is
// required on read; InvalidArgument when it is missing or not kDatasetFormat, or when a
// present field has the wrong type.
std::string SerializeDatasetInfo(const DatasetInfo& info);
absl::StatusOr<DatasetInfo> ParseDatasetInfo(std::string_view text);

class DatasetWriter {
 public:
  // Creates root and its subdirectories (existing ones are reused; stale files in them are
  // not removed) and writes dataset.json. InvalidArgument when info.format is not
  // kDatasetFormat; Internal on a filesystem error.
  static absl::StatusOr<DatasetWriter> Create(const std::filesystem::path& root,
                                              const DatasetInfo& info);

  DatasetWriter(DatasetWriter&&) = default;
  DatasetWriter& operator=(DatasetWriter&&) = default;

  // Writes image/<frame>.jpg (bgr_image: CV_8UC3, BGR), radar/<frame>.csv and
  // calib/<frame>.txt. InvalidArgument on a bad id, an empty or non-8UC3 image or a
  // quality outside [1, 100]; AlreadyExists when the frame was already written.
  absl::Status WriteFrame(std::string_view frame_id, const cv::Mat& bgr_image, int jpeg_quality,
                          const std::vector<RadarPoint>& radar, const Calibration& calib);
  // As WriteFrame, but stores already-encoded JPEG bytes unchanged. The bytes are decoded
  // once to check them and learn the image size (InvalidArgument if they do not decode).
  absl::Status WriteFrameJpeg(std::string_view frame_id, std::string_view jpeg_bytes,
                              const std::vector<RadarPoint>& radar, const Calibration& calib);

  // Writes annotations/<id>.json. InvalidArgument when ValidateAnnotation fails or when the
  // frame was written by this writer with a different image size; AlreadyExists for a
  // repeated id.
  absl::Status WriteSample(const Annotation& annotation);

  // Writes splits/{train,val,test}.txt (sorted ids, one per line, all three files always)
  // and rewrites dataset.json with num_samples = number of samples written.
  // FailedPrecondition when a sample's frame was not written by this writer or when called
  // twice. Further Write* calls after Finish return FailedPrecondition.
  absl::Status Finish();

  const std::filesystem::path& root() const { return root_; }
  int num_frames() const { return static_cast<int>(frame_sizes_.size()); }
  int num_samples() const { return static_cast<int>(sample_frames_.size()); }

 private:
  DatasetWriter(std::filesystem::path root, DatasetInfo info)
      : root_(std::move(root)), info_(std::move(info)) {}
  absl::Status WriteFrameFiles(std::string_view frame_id, std::string_view jpeg_bytes, int height,
                               int width, const std::vector<RadarPoint>& radar,
                               const Calibration& calib);
  absl::Status CheckOpen() const;

  std::filesystem::path root_;
  DatasetInfo info_;
  std::map<std::string, std::pair<int, int>, std::less<>> frame_sizes_;  // id -> (h, w)
  std::map<std::string, std::string, std::less<>> sample_frames_;        // id -> frame
  std::set<std::string> split_ids_[3];                                   // by Split
  bool finished_ = false;
};

// One sample with the sensor data of its frame, as loaded by DatasetReader::ReadSample.
struct Sample {
  Annotation annotation;
  cv::Mat image;                  // BGR CV_8UC3; empty unless SampleParts::image
  std::string image_bytes;        // raw JPEG file; empty unless SampleParts::image_bytes
  std::vector<RadarPoint> radar;  // empty unless SampleParts::radar
  Calibration calibration;        // default unless SampleParts::calibration
};

// Which frame files ReadSample loads besides the annotation.
struct SampleParts {
  bool image = true;
  bool image_bytes = false;
  bool radar = true;
  bool calibration = true;
};

class DatasetReader {
 public:
  // Reads and validates dataset.json (NotFound when missing, InvalidArgument when the format
  // is not kDatasetFormat) and the split files. A missing split file reads as an empty
  // split; an invalid id in a split file is InvalidArgument naming file and line.
  static absl::StatusOr<DatasetReader> Open(const std::filesystem::path& root);

  const std::filesystem::path& root() const { return root_; }
  const DatasetInfo& info() const { return info_; }
  // Sample ids of a split, in file order (sorted when written by DatasetWriter).
  const std::vector<std::string>& ids(Split split) const;

  // InvalidArgument for an invalid id (no path is built from it) or a malformed file,
  // including an annotation whose `id` differs from the file name; NotFound when missing.
  absl::StatusOr<Annotation> ReadAnnotation(std::string_view id) const;
  // Decoded BGR CV_8UC3 image; InvalidArgument when the file does not decode.
  absl::StatusOr<cv::Mat> ReadImage(std::string_view frame) const;
  absl::StatusOr<std::string> ReadImageBytes(std::string_view frame) const;
  absl::StatusOr<std::vector<RadarPoint>> ReadRadar(std::string_view frame) const;
  absl::StatusOr<Calibration> ReadCalibration(std::string_view frame) const;
  // The annotation plus the requested parts of its frame; the first error wins. When the
  // image is loaded its size must equal the annotation's image_size (InvalidArgument).
  absl::StatusOr<Sample> ReadSample(std::string_view id, const SampleParts& parts = {}) const;

  std::filesystem::path ImagePath(std::string_view frame) const;
  std::filesystem::path RadarPath(std::string_view frame) const;
  std::filesystem::path CalibrationPath(std::string_view frame) const;
  std::filesystem::path AnnotationPath(std::string_view id) const;

 private:
  DatasetReader(std::filesystem::path root, DatasetInfo info)
      : root_(std::move(root)), info_(std::move(info)) {}

  std::filesystem::path root_;
  DatasetInfo info_;
  std::vector<std::string> ids_[3];  // by Split
};

}  // namespace potamoi::data
