# One folder per component, mirroring the source tree; tests/integration spans components.
foreach(component data synth engine server client integration)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
