# The gRPC API (wingman.v1) and the client side of grpc.health.v1, compiled by protoc and
# grpc_cpp_plugin into the library wingman_proto (headers under <build>/proto/).
set(WINGMAN_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/wingman/v1/wingman.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto
)
set(WINGMAN_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR})
set(WINGMAN_PROTO_SRCS)
foreach(proto ${WINGMAN_PROTOS})
  file(RELATIVE_PATH rel ${CMAKE_CURRENT_SOURCE_DIR} ${proto})
  string(REGEX REPLACE "\\.proto$" "" stem ${rel})
  set(outs ${WINGMAN_PROTO_OUT}/${stem}.pb.cc ${WINGMAN_PROTO_OUT}/${stem}.pb.h
           ${WINGMAN_PROTO_OUT}/${stem}.grpc.pb.cc ${WINGMAN_PROTO_OUT}/${stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${WINGMAN_PROTOC} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --cpp_out=${WINGMAN_PROTO_OUT} --grpc_out=${WINGMAN_PROTO_OUT}
            --plugin=protoc-gen-grpc=${WINGMAN_GRPC_CPP_PLUGIN} ${proto}
    DEPENDS ${proto}
    COMMENT "protoc ${rel}"
    VERBATIM)
  list(APPEND WINGMAN_PROTO_SRCS ${WINGMAN_PROTO_OUT}/${stem}.pb.cc
                                 ${WINGMAN_PROTO_OUT}/${stem}.grpc.pb.cc)
endforeach()

# Generated code: not held to the project's warning set.
add_library(wingman_proto STATIC ${WINGMAN_PROTO_SRCS})
target_include_directories(wingman_proto PUBLIC ${WINGMAN_PROTO_OUT})
target_link_libraries(wingman_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)

# The detector model file format (wingman.v1.DetectorModel, service/tracker/detector.h): plain
# protobuf messages without a service, in a library of their own so that the tracker links
# libprotobuf only, not gRPC.
set(WINGMAN_DETECTOR_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/wingman/v1/detector.proto)
set(WINGMAN_DETECTOR_PROTO_SRCS ${WINGMAN_PROTO_OUT}/wingman/v1/detector.pb.cc)
add_custom_command(
  OUTPUT ${WINGMAN_DETECTOR_PROTO_SRCS} ${WINGMAN_PROTO_OUT}/wingman/v1/detector.pb.h
  COMMAND ${WINGMAN_PROTOC} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
          --cpp_out=${WINGMAN_PROTO_OUT} ${WINGMAN_DETECTOR_PROTO}
  DEPENDS ${WINGMAN_DETECTOR_PROTO}
  COMMENT "protoc wingman/v1/detector.proto"
  VERBATIM)
add_library(wingman_detector_proto STATIC ${WINGMAN_DETECTOR_PROTO_SRCS})
target_include_directories(wingman_detector_proto PUBLIC ${WINGMAN_PROTO_OUT})
target_link_libraries(wingman_detector_proto PUBLIC protobuf::libprotobuf)

# Python stubs for examples/python (python3-grpcio + python3-protobuf), generated with protoc
# and grpc_python_plugin into <build>/python when the plugin is installed.
find_program(WINGMAN_GRPC_PYTHON_PLUGIN grpc_python_plugin)
if(WINGMAN_GRPC_PYTHON_PLUGIN)
  set(WINGMAN_PYTHON_OUT ${CMAKE_BINARY_DIR}/python)
  set(py_outs ${WINGMAN_PYTHON_OUT}/wingman/v1/wingman_pb2.py
              ${WINGMAN_PYTHON_OUT}/wingman/v1/wingman_pb2_grpc.py)
  add_custom_command(
    OUTPUT ${py_outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${WINGMAN_PYTHON_OUT}
    COMMAND ${WINGMAN_PROTOC} --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --python_out=${WINGMAN_PYTHON_OUT} --grpc_python_out=${WINGMAN_PYTHON_OUT}
            --plugin=protoc-gen-grpc_python=${WINGMAN_GRPC_PYTHON_PLUGIN}
            ${CMAKE_CURRENT_SOURCE_DIR}/wingman/v1/wingman.proto
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wingman/v1/wingman.proto
    COMMENT "protoc (python) wingman/v1/wingman.proto"
    VERBATIM)
  add_custom_target(wingman_python_stubs ALL DEPENDS ${py_outs})
endif()
