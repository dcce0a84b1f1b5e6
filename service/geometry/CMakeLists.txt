# Geometry of the answers to the navigation process: camera model and calibration files,
# range/bearing from boxes, follow waypoints and vision/radio fusion (SPEC section 3).
add_library(wingman_geometry
  camera.cc
  follow.cc
  range_bearing.cc
)
target_include_directories(wingman_geometry PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_geometry PUBLIC ${OpenCV_LIBS} Eigen3::Eigen absl::status
                                       absl::statusor absl::strings)
wingman_warnings(wingman_geometry)
