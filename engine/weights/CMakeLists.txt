# engine_weights: the .safetensors reader (format spec in format.h) and a writer.
potamoi_cc_library(NAME engine_weights SRCS reader.cc writer.cc
  PUBLIC_DEPS potamoi::engine_tensor potamoi::data nlohmann_json::nlohmann_json absl::strings)
