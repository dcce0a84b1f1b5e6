# Command-line tools of the service (wingman-track, wingman-train).

# wingman_track_tools: wingman-track's command line, scoring and rendering helpers (a library so
# that tests can reach them).
add_library(wingman_track_tools STATIC
  annotate.cc
  track_cli.cc
  track_stats.cc
)
target_include_directories(wingman_track_tools PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_track_tools PUBLIC wingman_tracker wingman_sequence ${OpenCV_LIBS}
                                          absl::strings absl::str_format absl::status
                                          absl::statusor absl::span)
wingman_warnings(wingman_track_tools)

# wingman-track: runs the tracker over one sequence and writes an annotated video, a contact
# sheet and the boxes (see track_cli.cc TrackUsage()).
add_executable(wingman-track track_main.cc)
target_link_libraries(wingman-track PRIVATE wingman_track_tools)
wingman_warnings(wingman-track)

# wingman_train_tools: wingman-train's command line (a library so that tests can reach it).
add_library(wingman_train_tools STATIC train_cli.cc)
target_include_directories(wingman_train_tools PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_train_tools PUBLIC wingman_tracker absl::strings absl::str_format
                                          absl::status absl::statusor absl::span)
wingman_warnings(wingman_train_tools)

# wingman-train: learns the detector H_d from annotated sequences or image folders and writes
# the model file (see train_cli.cc TrainUsage()).
add_executable(wingman-train train_main.cc)
target_link_libraries(wingman-train PRIVATE wingman_train_tools wingman_sequence)
wingman_warnings(wingman-train)
