# The client side: wingman::Client (the synchronous C++ client a planner links) and the CLI
# `wingman` (track / range / follow / sessions / health through the daemon).
add_library(wingman_client STATIC client.cc)
target_include_directories(wingman_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_client PUBLIC wingman_proto gRPC::grpc++ ${OpenCV_LIBS}
                                     absl::status absl::statusor absl::strings)
wingman_warnings(wingman_client)
