# Tests of service/tools: wingman-track's helpers (command line, scoring, rendering) and the
# binary itself, run as a subprocess.
wingman_test(tools_track_test SOURCES track_test.cc LIBS wingman_track_tools)

wingman_test(tools_track_binary_test SOURCES track_binary_test.cc
             LIBS wingman_sequence ${OpenCV_LIBS} absl::strings)
add_dependencies(tools_track_binary_test wingman-track)
target_compile_definitions(tools_track_binary_test PRIVATE
  WINGMAN_TRACK_BINARY="$<TARGET_FILE:wingman-track>")
