# engine_pre: image decode/resize/normalise and the RVP radar map (api engineer).
potamoi_cc_library(NAME engine_pre
  SRCS image_decode.cc image_tensor.cc jpeg_decode.cc preprocess_config.cc rvp_map.cc
  DEPS potamoi::engine_base potamoi::data absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json
       opencv_core opencv_imgproc opencv_imgcodecs JPEG::JPEG)
