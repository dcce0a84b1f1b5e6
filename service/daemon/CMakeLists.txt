# wingmand, the gRPC daemon: sessions (tracker + worker + newest-wins queue), frame decoding,
# the wingman.v1 handlers, health and reflection. wingman_daemon is a library so that tests can
# run the server in-process.
add_library(wingman_daemon STATIC
  camera_select.cc
  convert.cc
  frame_decode.cc
  frame_source.cc
  log.cc
  scheduling.cc
  server.cc
  service.cc
  session.cc
)
target_include_directories(wingman_daemon PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_daemon
  PUBLIC wingman_proto wingman_tracker wingman_geometry wingman_sequence gRPC::grpc++ ${OpenCV_LIBS}
         absl::status absl::statusor absl::strings absl::time Threads::Threads
  PRIVATE gRPC::grpc++_reflection)
wingman_warnings(wingman_daemon)

add_executable(wingmand wingmand_main.cc)
target_link_libraries(wingmand PRIVATE wingman_daemon absl::flags absl::flags_parse absl::flags_usage)
wingman_warnings(wingmand)
