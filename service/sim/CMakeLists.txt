# wingman-sim: the flight-scene simulator (true 3-D geometry: follower camera with intrinsics and
# distortion, leader quadrotor of known size, tandem flight paths, occluders, day/thermal looks).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)

# wingman_sim: the simulator library (FlightSimulator), its flights, geometry and writer.
add_library(wingman_sim STATIC
  geometry.cc
  flight.cc
  simulator.cc
  internal/quadrotor.cc
  internal/textures.cc
  writer.cc
  sim_cli.cc
)
target_include_directories(wingman_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_sim PUBLIC wingman_sequence ${OpenCV_LIBS} absl::status
                                  absl::statusor absl::strings absl::str_format absl::span)
wingman_warnings(wingman_sim)

# wingman-sim: writes a simulated flight to a directory (see sim_cli.h).
add_executable(wingman-sim sim_main.cc)
target_link_libraries(wingman-sim PRIVATE wingman_sim)
wingman_warnings(wingman-sim)
