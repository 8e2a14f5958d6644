# engine_model: config parsing, the network modules (one file each), Model and Session.
potamoi_cc_library(NAME engine_model
  SRCS
    albert.cc
    arw.cc
    config.cc
    fastvit.cc
    mhca.cc
    mhsca.cc
    model.cc
    module.cc
    pan.cc
    radar_encoder.cc
    rec_head.cc
    res_head.cc
  PUBLIC_DEPS potamoi::engine_ops potamoi::engine_weights nlohmann_json::nlohmann_json absl::strings)
