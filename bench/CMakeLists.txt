# Evaluation tool and benchmarks.

# wingman_eval: tracker adapters (wingman and the OpenCV trackers), the runner
# over sequences, and the reports (CSV, markdown, PNG plots, OTB result files).
add_library(wingman_eval
  eval/cli.cc
  eval/longterm_metrics.cc
  eval/report.cc
  eval/runner.cc
  eval/trackers.cc
)
target_include_directories(wingman_eval PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_eval PUBLIC wingman_sequence wingman_tracker ${OpenCV_LIBS}
                                   absl::strings absl::str_format absl::status absl::statusor
                                   absl::span)
wingman_warnings(wingman_eval)

# wingman-eval: runs trackers over OTB/UAV123-layout sequences and writes the reports.
add_executable(wingman-eval eval/eval_main.cc)
target_link_libraries(wingman-eval PRIVATE wingman_eval)
wingman_warnings(wingman-eval)

# wingman-cpu-bench: Google Benchmark timings of the CPU backend's steps and of a whole tracker
# update, on rendered frames (no data needed).
find_package(benchmark REQUIRED)
add_executable(wingman-cpu-bench cpu_bench.cc)
target_link_libraries(wingman-cpu-bench PRIVATE wingman_tracker wingman_kernels ${OpenCV_LIBS}
                                                  Eigen3::Eigen benchmark::benchmark)
wingman_warnings(wingman-cpu-bench)

# wingman-kernel-bench: every compute kernel and the whole per-frame chain, CPU and Vulkan side
# by side, sizes 32/64/128 cells, batches 1/9/25/64; --csv FILE (README, "Benchmarks"). Only the
# kernels library, Eigen's headers and the Vulkan loader (tests/vulkan: kernel_bench_links).
if(WINGMAN_VULKAN)
  add_executable(wingman-kernel-bench kernel_bench.cc)
  target_link_libraries(wingman-kernel-bench PRIVATE wingman_kernels wingman_kernels_vulkan
                                                     Eigen3::Eigen)
  wingman_warnings(wingman-kernel-bench)
endif()

# wingman-service-bench: the latency the gRPC service adds over the tracker alone, and the
# GetRangeBearing latency while sessions stream (in-process server on loopback).
add_executable(wingman-service-bench service_bench.cc)
target_link_libraries(wingman-service-bench PRIVATE wingman_daemon wingman_client wingman_sequence)
wingman_warnings(wingman-service-bench)

# wingman-lt-timing: frame times of the long-term machinery (block search on 1280x720 input, the
# cost of long_term where nothing is lost).
add_executable(wingman-lt-timing eval/lt_timing_main.cc)
target_link_libraries(wingman-lt-timing PRIVATE wingman_eval)
wingman_warnings(wingman-lt-timing)
