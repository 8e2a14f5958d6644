# The inference daemon, one target per leaf folder (docs/server.md has the design):
#   server_batcher  dynamic batcher (std + absl only: testable without gRPC)
#   server_metrics  Prometheus-style registry, text format, civetweb exposer
#   server_power    RAPL / CPU-model power and energy
#   server_config   flags, config file, environment, logging
#   server_service  gRPC callback service, pipeline, status conversion, server builder
#   server_engine_backend / server_fake_backend  what runs the model
#   potamoi-server (real engine), potamoi-server-fake (fake backend, for tests)

potamoi_cc_library(NAME server_batcher
  SRCS batcher/request_queue.cc batcher/dynamic_batcher.cc batcher/latency_model.cc
  DEPS absl::status absl::statusor absl::time absl::str_format Threads::Threads)

potamoi_cc_library(NAME server_metrics
  SRCS metrics/registry.cc metrics/text_serializer.cc metrics/exposer.cc metrics/metrics.cc
  DEPS absl::status absl::statusor absl::strings absl::synchronization civetweb::civetweb
       Threads::Threads)

potamoi_cc_library(NAME server_power
  SRCS power/rapl_reader.cc power/process_stats.cc power/power_monitor.cc
  DEPS absl::status absl::statusor absl::strings absl::synchronization absl::time
       spdlog::spdlog Threads::Threads)

potamoi_cc_library(NAME server_config
  SRCS config/server_config.cc config/logging.cc
  DEPS potamoi::data absl::status absl::statusor absl::strings CLI11::CLI11 spdlog::spdlog)

# The gRPC-facing layer needs the generated API, data/ for RLE mask strings, and
# engine_pre and engine_tokenizer for the engine's own calibration and prompt checks (so a
# bad one fails before queueing).
if(TARGET potamoi::proto AND TARGET potamoi::data)
  potamoi_cc_library(NAME server_service
    SRCS service/status_conversion.cc service/proto_conversion.cc service/worker_pool.cc
         service/pipeline.cc service/inference_service.cc service/stream_reactor.cc
         service/grpc_server.cc
    DEPS potamoi::server_batcher potamoi::server_metrics potamoi::server_power
         potamoi::server_config potamoi::proto potamoi::data potamoi::engine_pre
         potamoi::engine_tokenizer
         gRPC::grpc++ gRPC::grpc++_reflection
         absl::status absl::statusor absl::strings absl::synchronization absl::time
         spdlog::spdlog)

  # A stand-in model for tests and for running the daemon before the engine exists: it
  # validates inputs like the engine and sleeps a configurable time per batch.
  potamoi_cc_library(NAME server_fake_backend
    SRCS testing/fake_backend.cc
    DEPS potamoi::server_service)
  potamoi_cc_binary(NAME potamoi-server-fake SRCS main.cc
    DEPS potamoi::server_fake_backend)

  # The real daemon links the engine once another engineer's engine target exists.
  set(_engine_target "")
  foreach(_candidate potamoi::engine potamoi::engine_api potamoi::engine_model)
    if(TARGET ${_candidate})
      set(_engine_target ${_candidate})
      break()
    endif()
  endforeach()
  if(_engine_target)
    potamoi_cc_library(NAME server_engine_backend
      SRCS service/engine_backend.cc
      DEPS potamoi::server_service ${_engine_target})
    potamoi_cc_binary(NAME potamoi-server SRCS main.cc DEPS potamoi::server_engine_backend)
  else()
    message(STATUS "potamoi-server: no engine target yet; building only potamoi-server-fake")
  endif()
endif()
