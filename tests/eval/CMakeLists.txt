# Tests of bench/eval (tracker adapters, reports, the wingman-eval tool) and of the scoring they
# use (service/sequence/metrics.h).
add_library(wingman_eval_test_util STATIC test_sequence.cc)
target_link_libraries(wingman_eval_test_util PUBLIC ${OpenCV_LIBS} absl::status)
target_include_directories(wingman_eval_test_util PUBLIC ${CMAKE_SOURCE_DIR})
wingman_warnings(wingman_eval_test_util)

wingman_test(eval_metrics_test SOURCES metrics_test.cc LIBS wingman_eval)
wingman_test(eval_trackers_test SOURCES trackers_test.cc LIBS wingman_eval wingman_eval_test_util)
wingman_test(eval_report_test SOURCES report_test.cc LIBS wingman_eval wingman_eval_test_util)
wingman_test(eval_cli_test SOURCES cli_test.cc LIBS wingman_eval)
wingman_test(eval_end_to_end_test SOURCES end_to_end_test.cc
             LIBS wingman_eval wingman_eval_test_util)
# The end-to-end test also runs the binary, to check its exit codes.
add_dependencies(eval_end_to_end_test wingman-eval)
target_compile_definitions(eval_end_to_end_test PRIVATE
  WINGMAN_EVAL_BINARY="$<TARGET_FILE:wingman-eval>")
wingman_test(eval_longterm_metrics_test SOURCES longterm_metrics_test.cc LIBS wingman_eval)
