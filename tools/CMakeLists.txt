if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/synth/CMakeLists.txt)
  add_subdirectory(synth)
endif()
if(BUILD_TESTING)
  # The PyTorch reference: model, export, tokenizer, training, metrics.
  potamoi_py_test(NAME reference_py_test DIR ${CMAKE_CURRENT_SOURCE_DIR}/reference/tests
    ENV "PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}/reference")
endif()
