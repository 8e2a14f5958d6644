# potamoi::data — WaterVG-format dataset reader/writer and COCO RLE (docs/dataset.md).
potamoi_cc_library(NAME data
  SRCS
    annotation_json.cc
    calibration.cc
    dataset_info.cc
    dataset_reader.cc
    dataset_writer.cc
    enums.cc
    radar_csv.cc
    rle.cc
    image_header.cc
    file_io.cc
    internal/json_fields.cc
    internal/number_text.cc
  PUBLIC_DEPS
    absl::status
    absl::statusor
    absl::strings
    absl::str_format
    nlohmann_json::nlohmann_json
    opencv_core
    opencv_imgcodecs)
