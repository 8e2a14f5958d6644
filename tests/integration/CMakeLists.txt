# Cross-component tests (label "server" for the daemon's): a real gRPC server on
# loopback, in-process with the fake backend (server_e2e_test), or the daemon binaries as
# subprocesses (server_process_test: health, SIGTERM drain, a real Prometheus scraping
# it, and the real engine on a tiny exported model when both exist), plus the Python
# tests: the client against potamoi-server-fake, hostile inputs against potamoi-server.
if(TARGET potamoi::server_fake_backend)
  find_program(POTAMOI_PROMETHEUS prometheus)
  find_program(POTAMOI_OPENSSL openssl)
  foreach(_tool POTAMOI_PROMETHEUS POTAMOI_OPENSSL)
    if(NOT ${_tool})
      set(${_tool} "")
    endif()
  endforeach()

  potamoi_cc_test(NAME server_e2e_test SRCS server_e2e_test.cc tls_test.cc
    DEPS potamoi::server_fake_backend LABELS server TIMEOUT 300
    ENV "POTAMOI_OPENSSL=${POTAMOI_OPENSSL}")

  set(_server_bin "")
  if(TARGET potamoi-server)
    set(_server_bin $<TARGET_FILE:potamoi-server>)
  endif()
  potamoi_cc_test(NAME server_process_test SRCS server_process_test.cc
    DEPS potamoi::server_fake_backend LABELS server TIMEOUT 300
    ENV "POTAMOI_SERVER_FAKE=$<TARGET_FILE:potamoi-server-fake>;POTAMOI_SERVER=${_server_bin};POTAMOI_PROMETHEUS=${POTAMOI_PROMETHEUS}")
  add_dependencies(server_process_test potamoi-server-fake)
  if(TARGET potamoi-server)
    add_dependencies(server_process_test potamoi-server)
  endif()

  # test_python_client.py against the fake backend, test_hostile_inputs.py against the
  # real daemon on a tiny exported model.
  potamoi_py_test(NAME server_python_client_test DIR ${CMAKE_CURRENT_SOURCE_DIR}/python
    LABELS server TIMEOUT 300
    ENV "POTAMOI_PYTHON_STUBS=${POTAMOI_PYTHON_STUBS_DIR};POTAMOI_SERVER_FAKE=$<TARGET_FILE:potamoi-server-fake>;POTAMOI_SERVER=${_server_bin}")
endif()
