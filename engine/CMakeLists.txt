# The inference engine (docs/engine.md). One library per folder, named engine_<folder>.
# Dependencies point down: base <- tensor <- ops <- weights <- model <- api.
foreach(sub base tensor ops weights model tokenizer cache pre post api bench tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
