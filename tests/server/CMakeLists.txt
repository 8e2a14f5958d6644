find_program(POTAMOI_PROMTOOL promtool)
if(NOT POTAMOI_PROMTOOL)
  set(POTAMOI_PROMTOOL "")
endif()

# Unit tests of the daemon's parts (label "server"). The batcher tests need only
# std + absl; the service-level tests run a real gRPC server on loopback and live in
# tests/integration/.
potamoi_cc_test(NAME server_batcher_test SRCS dynamic_batcher_test.cc request_queue_test.cc
  latency_model_test.cc
  DEPS potamoi::server_batcher LABELS server TIMEOUT 120)
potamoi_cc_test(NAME server_metrics_test SRCS registry_test.cc exposer_test.cc
  DEPS potamoi::server_metrics LABELS server TIMEOUT 120
  ENV "POTAMOI_PROMTOOL=${POTAMOI_PROMTOOL}")
potamoi_cc_test(NAME server_power_test SRCS power_monitor_test.cc
  DEPS potamoi::server_power LABELS server TIMEOUT 120)
potamoi_cc_test(NAME server_config_test SRCS server_config_test.cc
  DEPS potamoi::server_config LABELS server TIMEOUT 120)
# The request pipeline (preprocessing pool, batcher, instance threads) on the fake
# backend, without gRPC: one answer per job, also when Stop() races with Submit().
if(TARGET potamoi::server_fake_backend)
  potamoi_cc_test(NAME server_pipeline_test SRCS pipeline_test.cc
    DEPS potamoi::server_fake_backend LABELS server TIMEOUT 120)
endif()

# The shipped alert rules against their own unit tests, and the sample Prometheus config
# (deploy/prometheus), so that a renamed metric or a broken rule fails here.
if(POTAMOI_PROMTOOL)
  set(prometheus_dir ${PROJECT_SOURCE_DIR}/deploy/prometheus)
  add_test(NAME deploy_alert_rules_test COMMAND ${POTAMOI_PROMTOOL} test rules alerts_test.yml
           WORKING_DIRECTORY ${prometheus_dir})
  add_test(NAME deploy_prometheus_config_test
           COMMAND ${POTAMOI_PROMTOOL} check config prometheus.yml
           WORKING_DIRECTORY ${prometheus_dir})
  set_tests_properties(deploy_alert_rules_test deploy_prometheus_config_test
                       PROPERTIES LABELS server TIMEOUT 60)
endif()
