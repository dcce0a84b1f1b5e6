# The client side: wingman::Client (the synchronous C++ client a planner links) and the CLI
# `wingman` (track / range / follow / sessions / health through the daemon).
add_library(wingman_client STATIC client.cc)
target_include_directories(wingman_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_client PUBLIC wingman_proto gRPC::grpc++ ${OpenCV_LIBS}
                                     absl::status absl::statusor absl::strings)
wingman_warnings(wingman_client)

# wingman: the CLI (see cli_main.cc for its commands).
add_executable(wingman-cli cli_main.cc)
set_target_properties(wingman-cli PROPERTIES OUTPUT_NAME wingman)
target_link_libraries(wingman-cli PRIVATE wingman_client wingman_geometry wingman_sequence
                                          absl::strings absl::str_format)
wingman_warnings(wingman-cli)
