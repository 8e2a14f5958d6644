# potamoi-bench: engine latency/throughput (api engineer). Needs engine_api.
if(NOT TARGET engine_api)
  return()
endif()
potamoi_cc_binary(NAME potamoi-bench SRCS potamoi_bench.cc
  DEPS potamoi::engine_api CLI11::CLI11 nlohmann_json::nlohmann_json)
