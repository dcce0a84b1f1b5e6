# The perception service: tracker core, sequence sources, geometry (range/bearing, waypoints) and
# the gRPC daemon wingmand.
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
add_subdirectory(sim)
add_subdirectory(geometry)
add_subdirectory(tools)
add_subdirectory(daemon)
