# Client tests (label "client"): metrics by hand and against the Python reference,
# and every subcommand against a real server on loopback.
potamoi_cc_test(NAME client_eval_test
  SRCS coco_eval_test.cc mask_iou_test.cc evaluator_test.cc
  DEPS potamoi::client_eval
  LABELS client)

# The same predictions file scored here and by tools/reference/potamoi_ref/metrics.py.
potamoi_cc_test(NAME client_eval_python_parity_test
  SRCS python_parity_test.cc
  DEPS potamoi::client_eval
  LABELS client)

potamoi_cc_test(NAME client_output_test
  SRCS output_test.cc
  DEPS potamoi::client_output
  LABELS client)

if(TARGET potamoi::client_rpc)
  potamoi_cc_test(NAME client_unit_test
    SRCS bench_stats_test.cc load_generator_test.cc rpc_test.cc
    DEPS potamoi::client_bench potamoi::client_rpc
    LABELS client)
endif()

# Every subcommand against potamoi-server (or potamoi-server-fake) on loopback; skips when
# the server, potamoi-synth or the client is not built. Build those first:
#   cmake --build build --target potamoi-client potamoi-server potamoi-synth
if(TARGET potamoi-client)
  potamoi_cc_test(NAME client_e2e_test
    SRCS client_e2e_test.cc
    DEPS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs potamoi::proto gRPC::grpc++
    LABELS client
    TIMEOUT 900)
  # Only the client is a build dependency: the server and potamoi-synth are others' targets
  # (built by `all`), and the test skips while they are missing.
  add_dependencies(client_e2e_test potamoi-client)
endif()

set_tests_properties(client_eval_python_parity_test PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
if(TARGET client_e2e_test)
  set_tests_properties(client_e2e_test PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()
