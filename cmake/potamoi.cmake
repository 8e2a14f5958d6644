# Build helpers: every target gets the same warnings and sanitizer flags.
#   potamoi_cc_library(NAME engine_ops SRCS a.cc b.cc DEPS potamoi::data)
#   potamoi_cc_binary(NAME potamoi-synth SRCS main.cc DEPS ...)
#   potamoi_cc_test(NAME rle_test SRCS rle_test.cc DEPS potamoi::data [LABELS slow])

if(POTAMOI_ASAN AND POTAMOI_TSAN)
  message(FATAL_ERROR "POTAMOI_ASAN and POTAMOI_TSAN cannot be combined")
endif()

set(POTAMOI_COMPILE_OPTIONS -Wall -Wextra)
# GCC 12 reports -Wrestrict inside libstdc++'s std::string concatenation at -O2 (GCC bug
# 105329, fixed in 13): false positives in system headers, so that one check is off there.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND POTAMOI_COMPILE_OPTIONS -Wno-restrict)
endif()
set(POTAMOI_LINK_OPTIONS)
if(POTAMOI_NATIVE)
  list(APPEND POTAMOI_COMPILE_OPTIONS -march=native)
  # With AVX-512 enabled everywhere, GCC 12 flags the `__Y` placeholder inside its own
  # intrinsics (reached through Eigen) as maybe-uninitialized in every file that uses Eigen:
  # a false positive in system headers (the portable build limits this to gemm_avx512.cc).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    list(APPEND POTAMOI_COMPILE_OPTIONS -Wno-maybe-uninitialized)
  endif()
endif()
if(POTAMOI_ASAN)
  list(APPEND POTAMOI_COMPILE_OPTIONS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  list(APPEND POTAMOI_LINK_OPTIONS -fsanitize=address,undefined)
endif()
if(POTAMOI_TSAN)
  list(APPEND POTAMOI_COMPILE_OPTIONS -fsanitize=thread -fno-omit-frame-pointer)
  list(APPEND POTAMOI_LINK_OPTIONS -fsanitize=thread)
endif()

function(_potamoi_apply_flags target)
  target_compile_options(${target} PRIVATE ${POTAMOI_COMPILE_OPTIONS})
  target_link_options(${target} PRIVATE ${POTAMOI_LINK_OPTIONS})
endfunction()

function(potamoi_cc_library)
  cmake_parse_arguments(P "" "NAME" "SRCS;DEPS;PUBLIC_DEPS" ${ARGN})
  add_library(${P_NAME} STATIC ${P_SRCS})
  add_library(potamoi::${P_NAME} ALIAS ${P_NAME})
  target_include_directories(${P_NAME} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  target_link_libraries(${P_NAME} PUBLIC ${P_PUBLIC_DEPS} ${P_DEPS})
  _potamoi_apply_flags(${P_NAME})
endfunction()

function(potamoi_cc_binary)
  cmake_parse_arguments(P "" "NAME" "SRCS;DEPS" ${ARGN})
  add_executable(${P_NAME} ${P_SRCS})
  target_include_directories(${P_NAME} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  target_link_libraries(${P_NAME} PRIVATE ${P_DEPS})
  _potamoi_apply_flags(${P_NAME})
endfunction()

# Tests run from the build tree; POTAMOI_SOURCE_DIR / POTAMOI_BINARY_DIR reach them as
# environment variables so they can find scripts and built tools.
function(potamoi_cc_test)
  cmake_parse_arguments(P "" "NAME;TIMEOUT" "SRCS;DEPS;LABELS;ENV" ${ARGN})
  add_executable(${P_NAME} ${P_SRCS})
  target_include_directories(${P_NAME} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  target_link_libraries(${P_NAME} PRIVATE ${P_DEPS} GTest::gtest GTest::gtest_main GTest::gmock)
  _potamoi_apply_flags(${P_NAME})
  add_test(NAME ${P_NAME} COMMAND ${P_NAME})
  if(NOT P_TIMEOUT)
    set(P_TIMEOUT 300)
  endif()
  set_tests_properties(${P_NAME} PROPERTIES TIMEOUT ${P_TIMEOUT} LABELS "${P_LABELS}"
    ENVIRONMENT "POTAMOI_SOURCE_DIR=${PROJECT_SOURCE_DIR};POTAMOI_BINARY_DIR=${PROJECT_BINARY_DIR};${P_ENV}")
endfunction()

# Python unittest suites, run with Debian's interpreter.
function(potamoi_py_test)
  cmake_parse_arguments(P "" "NAME;DIR;TIMEOUT" "LABELS;ENV" ${ARGN})
  add_test(NAME ${P_NAME}
    COMMAND ${Python3_EXECUTABLE} -m unittest discover -s ${P_DIR} -t ${P_DIR}/..
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  if(NOT P_TIMEOUT)
    set(P_TIMEOUT 600)
  endif()
  set_tests_properties(${P_NAME} PROPERTIES TIMEOUT ${P_TIMEOUT} LABELS "${P_LABELS}"
    ENVIRONMENT "POTAMOI_SOURCE_DIR=${PROJECT_SOURCE_DIR};POTAMOI_BINARY_DIR=${PROJECT_BINARY_DIR};${P_ENV}")
endfunction()
