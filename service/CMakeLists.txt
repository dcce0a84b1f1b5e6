# The perception service: tracker core, sequence sources, geometry (range/bearing, waypoints) and
# the gRPC daemon wingmand.
add_library(wingman_tracker
  tracker/tracker.cc
  tracker/options.cc
  tracker/kalman.cc
  tracker/longterm.cc
  tracker/detector.cc
  tracker/motion.cc
)
target_include_directories(wingman_tracker PUBLIC ${CMAKE_SOURCE_DIR})
# The detector trains from sequence sources (wingman_sequence) and stores its model as a
# protobuf message (wingman_detector_proto: libprotobuf only, no gRPC).
target_link_libraries(wingman_tracker PUBLIC wingman_kernels wingman_sequence Eigen3::Eigen
                                      PRIVATE wingman_detector_proto absl::strings)
wingman_warnings(wingman_tracker)

add_subdirectory(sequence)
add_subdirectory(sim)
add_subdirectory(geometry)
add_subdirectory(tools)
add_subdirectory(daemon)
