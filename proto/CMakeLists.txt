# The API as ONE generated-code library, `proto` (alias potamoi::proto), in the manner of
# gRPC examples/cpp helloworld's hw_grpc_proto: protoc + grpc_cpp_plugin write
# <build>/proto/potamoi/v1/grounding{.pb,.grpc.pb}.{h,cc}; consumers include
# "potamoi/v1/grounding.grpc.pb.h". Python stubs (grounding_pb2{,_grpc}.py) go to
# <build>/python/potamoi/v1 for the Python client test and scripts/demo.

# The compiler and plugins: CMake targets where the packages export them, else PATH.
if(TARGET protobuf::protoc)
  set(POTAMOI_PROTOC $<TARGET_FILE:protobuf::protoc>)
else()
  find_program(POTAMOI_PROTOC protoc REQUIRED)
endif()
if(TARGET gRPC::grpc_cpp_plugin)
  set(POTAMOI_GRPC_CPP_PLUGIN $<TARGET_FILE:gRPC::grpc_cpp_plugin>)
else()
  find_program(POTAMOI_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
endif()
find_program(POTAMOI_GRPC_PYTHON_PLUGIN grpc_python_plugin)

set(_proto_dir ${CMAKE_CURRENT_SOURCE_DIR})
set(_protos potamoi/v1/grounding.proto)
set(_cc_out ${CMAKE_CURRENT_BINARY_DIR})
set(_py_out ${PROJECT_BINARY_DIR}/python)

set(_cc_srcs)
set(_py_srcs)
foreach(_proto IN LISTS _protos)
  string(REGEX REPLACE "\\.proto$" "" _stem ${_proto})
  set(_gen ${_cc_out}/${_stem}.pb.cc ${_cc_out}/${_stem}.pb.h
           ${_cc_out}/${_stem}.grpc.pb.cc ${_cc_out}/${_stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${_gen}
    COMMAND ${POTAMOI_PROTOC}
      --proto_path=${_proto_dir}
      --cpp_out=${_cc_out}
      --grpc_out=${_cc_out}
      --plugin=protoc-gen-grpc=${POTAMOI_GRPC_CPP_PLUGIN}
      ${_proto_dir}/${_proto}
    DEPENDS ${_proto_dir}/${_proto}
    COMMENT "protoc (C++/gRPC) ${_proto}"
    VERBATIM)
  list(APPEND _cc_srcs ${_gen})

  set(_py ${_py_out}/${_stem}_pb2.py ${_py_out}/${_stem}_pb2_grpc.py)
  if(POTAMOI_GRPC_PYTHON_PLUGIN)
    set(_py_cmd ${POTAMOI_PROTOC} --proto_path=${_proto_dir} --python_out=${_py_out}
        --grpc_out=${_py_out} --plugin=protoc-gen-grpc=${POTAMOI_GRPC_PYTHON_PLUGIN})
  else()
    # python3-grpc-tools ships its own protoc.
    set(_py_cmd ${Python3_EXECUTABLE} -m grpc_tools.protoc --proto_path=${_proto_dir}
        --python_out=${_py_out} --grpc_python_out=${_py_out})
  endif()
  add_custom_command(
    OUTPUT ${_py}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_py_out}
    COMMAND ${_py_cmd} ${_proto_dir}/${_proto}
    DEPENDS ${_proto_dir}/${_proto}
    COMMENT "protoc (Python/gRPC) ${_proto}"
    VERBATIM)
  list(APPEND _py_srcs ${_py})
endforeach()

add_library(proto STATIC ${_cc_srcs})
add_library(potamoi::proto ALIAS proto)
target_include_directories(proto PUBLIC ${_cc_out})
target_link_libraries(proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to warn about.
set_target_properties(proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# `proto_python` is built by `all`; the Python client test and scripts/demo need it.
add_custom_target(proto_python ALL DEPENDS ${_py_srcs})
set(POTAMOI_PYTHON_STUBS_DIR ${_py_out} CACHE INTERNAL "Generated Python gRPC stubs")
