# Tests of service/tools: wingman-track's and wingman-train's helpers (command lines, scoring,
# rendering) and the binaries themselves, run as subprocesses.
wingman_test(tools_track_test SOURCES track_test.cc LIBS wingman_track_tools)

wingman_test(tools_track_binary_test SOURCES track_binary_test.cc
             LIBS wingman_sequence ${OpenCV_LIBS} absl::strings)
add_dependencies(tools_track_binary_test wingman-track)
target_compile_definitions(tools_track_binary_test PRIVATE
  WINGMAN_TRACK_BINARY="$<TARGET_FILE:wingman-track>")

wingman_test(tools_train_test SOURCES train_test.cc LIBS wingman_train_tools)

wingman_test(tools_train_binary_test SOURCES train_binary_test.cc
             LIBS wingman_tracker wingman_sequence ${OpenCV_LIBS} absl::strings)
add_dependencies(tools_train_binary_test wingman-train wingman-track)
target_compile_definitions(tools_train_binary_test PRIVATE
  WINGMAN_TRAIN_BINARY="$<TARGET_FILE:wingman-train>"
  WINGMAN_TRACK_BINARY="$<TARGET_FILE:wingman-track>")
