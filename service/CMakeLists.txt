# The perception service: tracker core, sequence sources, and (later) the gRPC daemon.
add_library(wingman_tracker
  tracker/tracker.cc
  tracker/options.cc
  tracker/kalman.cc
  tracker/longterm.cc
)
target_include_directories(wingman_tracker PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_tracker PUBLIC wingman_kernels Eigen3::Eigen)
wingman_warnings(wingman_tracker)

add_subdirectory(sequence)
add_subdirectory(tools)
