# potamoi-client: ground / stream / bench / eval / info against the Grounding service.
# Targets (docs/client.md):
#   client_output    tables, overlays, the latency-throughput plot, progress bar (no gRPC)
#   client_eval      COCO box AP/AR and mIoU, predictions JSON lines (no gRPC)
#   client_rpc       channels (round-robin, TLS, token), retries, inputs -> requests
#   client_bench     load generator, statistics, bench printers
#   client_commands  the subcommands
#   potamoi-client   the binary
potamoi_cc_library(NAME client_output
  SRCS output/table.cc output/overlay.cc output/plot.cc output/progress.cc
  DEPS potamoi::data opencv_core opencv_imgproc opencv_imgcodecs absl::strings)

potamoi_cc_library(NAME client_eval
  SRCS eval/coco_eval.cc eval/mask_iou.cc eval/predictions.cc eval/evaluator.cc
       eval/radar_accuracy.cc
  DEPS potamoi::data potamoi::client_output nlohmann_json::nlohmann_json absl::strings)

if(NOT TARGET potamoi::proto)
  message(STATUS "client: potamoi::proto missing; building only client_output and client_eval")
  return()
endif()

potamoi_cc_library(NAME client_rpc
  SRCS rpc/connection.cc rpc/inputs.cc rpc/response.cc
  DEPS potamoi::proto potamoi::data potamoi::client_eval gRPC::grpc++ absl::strings
       opencv_imgcodecs)

potamoi_cc_library(NAME client_bench
  SRCS bench/stats.cc bench/load_generator.cc bench/unary_drivers.cc bench/stream_drivers.cc
       bench/report.cc
  DEPS potamoi::client_rpc potamoi::client_output absl::strings Threads::Threads)

# The synthetic generator is optional: bench/stream --synthetic needs it.
if(TARGET potamoi::tools_synth)
  set(_client_synth_src commands/synthetic_source.cc)
  set(_client_synth_dep potamoi::tools_synth)
else()
  set(_client_synth_src commands/synthetic_source_stub.cc)
  set(_client_synth_dep)
endif()

potamoi_cc_library(NAME client_commands
  SRCS commands/command.cc commands/ground.cc commands/stream.cc commands/bench.cc
       commands/eval.cc commands/info.cc commands/overlay_util.cc commands/input_source.cc
       ${_client_synth_src}
  DEPS potamoi::client_bench potamoi::client_rpc potamoi::client_eval potamoi::client_output
       CLI11::CLI11 ${_client_synth_dep})

potamoi_cc_binary(NAME potamoi-client SRCS main.cc DEPS potamoi::client_commands)
