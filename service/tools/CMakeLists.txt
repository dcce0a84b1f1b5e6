# Command-line tools of the service (wingman-track).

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
