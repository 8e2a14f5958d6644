# engine_base: status macros, checks, the intra-op thread pool, JSON excerpts for errors.
potamoi_cc_library(NAME engine_base SRCS thread_pool.cc json_excerpt.cc
  PUBLIC_DEPS absl::status absl::statusor absl::function_ref absl::base Threads::Threads
  nlohmann_json::nlohmann_json)
