# Engine tests (label "engine": ctest -L engine). Network-core tests are listed here;
# the api engineer's tests live in api_tests.cmake.
potamoi_cc_test(NAME engine_base_test SRCS base_test.cc DEPS potamoi::engine_tensor LABELS engine)
potamoi_cc_test(NAME engine_weights_test SRCS weights_test.cc DEPS potamoi::engine_weights LABELS engine)
potamoi_cc_test(NAME engine_ops_conformance_test SRCS ops_conformance_test.cc
  DEPS potamoi::engine_ops_reference LABELS engine)
add_test(NAME engine_gemm_isa_symbols
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_isa_symbols.sh "$<TARGET_OBJECTS:engine_ops>"
  COMMAND_EXPAND_LISTS)
set_tests_properties(engine_gemm_isa_symbols PROPERTIES LABELS engine)
if(TARGET engine_model)
  potamoi_cc_test(NAME engine_model_test SRCS model_test.cc DEPS potamoi::engine_model potamoi::engine_weights
    LABELS engine)
  if(TARGET potamoi-engine-info)
    add_dependencies(engine_model_test potamoi-engine-info)  # InfoToolAgreesWithTheReferenceCounter
  endif()
  # Parity against the PyTorch reference: fixtures are generated at test time into
  # <build>/fixtures by tools/reference/fixtures.py (not committed).
  potamoi_cc_test(NAME engine_parity_test SRCS parity_test.cc DEPS potamoi::engine_model LABELS engine
    TIMEOUT 1800 ENV "POTAMOI_FIXTURE_DIR=${PROJECT_BINARY_DIR}/fixtures")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/api_tests.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/api_tests.cmake)
endif()
