# engine_cache: the prompt cache shared by the Engines of one Model (api engineer).
potamoi_cc_library(NAME engine_cache SRCS prompt_cache.cc
  DEPS absl::synchronization absl::flat_hash_map)
