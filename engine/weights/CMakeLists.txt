# engine_weights: the .safetensors reader (format spec in format.h) and a writer.
potamoi_cc_library(NAME engine_weights SRCS file_bytes.cc reader.cc writer.cc
  PUBLIC_DEPS potamoi::engine_tensor nlohmann_json::nlohmann_json absl::strings)
