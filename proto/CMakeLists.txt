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
