# Engine tests of the api engineer (pre_, post_, tokenizer_, cache_, api_ prefixes).
# Included from tests/engine/CMakeLists.txt.
#
# The reference's parity fixtures are generated once per ctest run into the build tree
# (tools/reference/fixtures.py, ~6 s; not committed); each test also generates a private
# copy when run on its own without POTAMOI_API_FIXTURES.
add_test(NAME api_fixtures_setup
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/reference/fixtures.py
          --out ${PROJECT_BINARY_DIR}/api_fixtures)
set_tests_properties(api_fixtures_setup PROPERTIES FIXTURES_SETUP api_fixtures LABELS engine
  TIMEOUT 600)
set(_api_fixture_env "POTAMOI_API_FIXTURES=${PROJECT_BINARY_DIR}/api_fixtures")

potamoi_cc_test(NAME tokenizer_test SRCS ${CMAKE_CURRENT_LIST_DIR}/tokenizer_test.cc
  DEPS potamoi::engine_tokenizer LABELS engine)
potamoi_cc_test(NAME cache_prompt_cache_test SRCS ${CMAKE_CURRENT_LIST_DIR}/cache_prompt_cache_test.cc
  DEPS potamoi::engine_cache LABELS engine)
potamoi_cc_test(NAME pre_test SRCS ${CMAKE_CURRENT_LIST_DIR}/pre_test.cc
  DEPS potamoi::engine_pre nlohmann_json::nlohmann_json LABELS engine ENV ${_api_fixture_env})
potamoi_cc_test(NAME post_test SRCS ${CMAKE_CURRENT_LIST_DIR}/post_test.cc
  DEPS potamoi::engine_post potamoi::data nlohmann_json::nlohmann_json opencv_imgproc LABELS engine
  ENV ${_api_fixture_env})
set_tests_properties(pre_test post_test PROPERTIES FIXTURES_REQUIRED api_fixtures)
potamoi_cc_test(NAME jpeg_decode_test SRCS ${CMAKE_CURRENT_LIST_DIR}/jpeg_decode_test.cc
  DEPS potamoi::engine_pre opencv_imgproc JPEG::JPEG LABELS engine)
potamoi_cc_test(NAME post_radar_check_test SRCS ${CMAKE_CURRENT_LIST_DIR}/radar_check_test.cc
  DEPS potamoi::engine_post nlohmann_json::nlohmann_json LABELS engine
  ENV "POTAMOI_RADAR_CHECK_PHRASES=${CMAKE_CURRENT_LIST_DIR}/radar_check_phrases.json"
      "POTAMOI_RADAR_CHECK_SOUP=${CMAKE_CURRENT_LIST_DIR}/radar_check_soup.json")
potamoi_cc_test(NAME post_prompt_words_test SRCS ${CMAKE_CURRENT_LIST_DIR}/prompt_words_test.cc
  DEPS potamoi::engine_post LABELS engine)
potamoi_cc_test(NAME post_position_check_test SRCS ${CMAKE_CURRENT_LIST_DIR}/position_check_test.cc
  DEPS potamoi::engine_post nlohmann_json::nlohmann_json LABELS engine
  ENV "POTAMOI_POSITION_CHECK_PHRASES=${CMAKE_CURRENT_LIST_DIR}/position_check_phrases.json"
      "POTAMOI_POSITION_CHECK_SOUP=${CMAKE_CURRENT_LIST_DIR}/position_check_soup.json")
potamoi_cc_test(NAME post_color_check_test SRCS ${CMAKE_CURRENT_LIST_DIR}/color_check_test.cc
  DEPS potamoi::engine_post nlohmann_json::nlohmann_json opencv_core opencv_imgproc LABELS engine
  ENV "POTAMOI_COLOR_CHECK_PHRASES=${CMAKE_CURRENT_LIST_DIR}/color_check_phrases.json"
      "POTAMOI_COLOR_CHECK_PIXELS=${CMAKE_CURRENT_LIST_DIR}/color_check_pixels.json")
potamoi_cc_test(NAME post_count_check_test SRCS ${CMAKE_CURRENT_LIST_DIR}/count_check_test.cc
  DEPS potamoi::engine_post nlohmann_json::nlohmann_json LABELS engine
  ENV "POTAMOI_COUNT_CHECK_PHRASES=${CMAKE_CURRENT_LIST_DIR}/count_check_phrases.json")

# Tests that need the network (engine_model) and the facade.
if(TARGET engine_api)
  foreach(t api_parity_test api_bad_input_test)
    potamoi_cc_test(NAME ${t} SRCS ${CMAKE_CURRENT_LIST_DIR}/${t}.cc
      DEPS potamoi::engine_api potamoi::data nlohmann_json::nlohmann_json opencv_imgcodecs
      LABELS engine TIMEOUT 900 ENV ${_api_fixture_env})
    set_tests_properties(${t} PROPERTIES FIXTURES_REQUIRED api_fixtures)
  endforeach()
endif()
