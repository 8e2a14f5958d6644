# engine_tokenizer: ALBERT normaliser + SentencePiece (api engineer).
# The Unicode tables are generated from the reference's Python (same Unicode version).
set(_potamoi_unicode_inc ${PROJECT_BINARY_DIR}/engine/tokenizer/unicode_tables.inc)
add_custom_command(
  OUTPUT ${_potamoi_unicode_inc}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/engine/tokenizer
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/gen_unicode_tables.py ${_potamoi_unicode_inc}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gen_unicode_tables.py
  COMMENT "Generating the tokenizer's Unicode tables")
# SentencePiece is a dlopened plugin (sentencepiece_model.h says why). It goes to lib/potamoi/
# of the build tree, the same place relative to the binaries' bin/ as when installed.
add_library(potamoi_spm MODULE sentencepiece_plugin.cc)
target_include_directories(potamoi_spm PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(potamoi_spm PRIVATE PkgConfig::SentencePiece)
set_target_properties(potamoi_spm PROPERTIES PREFIX "lib" OUTPUT_NAME potamoi_spm
  CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/potamoi)
_potamoi_apply_flags(potamoi_spm)
install(TARGETS potamoi_spm LIBRARY DESTINATION lib/potamoi)

potamoi_cc_library(NAME engine_tokenizer
  SRCS normalizer.cc sentencepiece_loader.cc tokenizer.cc ${_potamoi_unicode_inc}
  DEPS absl::status absl::statusor absl::strings ${CMAKE_DL_LIBS})
target_compile_definitions(engine_tokenizer PRIVATE
  POTAMOI_SPM_PLUGIN_BUILD_PATH="$<TARGET_FILE:potamoi_spm>")
add_dependencies(engine_tokenizer potamoi_spm)
