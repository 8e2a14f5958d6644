# engine_api: the engine's public facade (api engineer). Needs engine_model (added
# before this folder by engine/CMakeLists.txt); skipped until it exists.
if(NOT TARGET engine_model)
  message(STATUS "engine_api: engine_model not available yet; skipping")
  return()
endif()
potamoi_cc_library(NAME engine_api
  SRCS engine.cc model_state.cc
  DEPS potamoi::engine_model potamoi::engine_pre potamoi::engine_post potamoi::engine_tokenizer
       potamoi::engine_cache potamoi::data absl::synchronization absl::flat_hash_map)
