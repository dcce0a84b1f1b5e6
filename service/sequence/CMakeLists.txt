# Frame sources: OTB/UAV123 sequences on disk and the built-in synthetic generator; the scoring
# of tracker results against their ground truth (metrics.h: IoU, success AUC, precision), shared
# by wingman-eval and wingman-track.
add_library(wingman_sequence
  sequence.cc
  synthetic.cc
  metrics.cc
)
target_include_directories(wingman_sequence PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_sequence PUBLIC ${OpenCV_LIBS} absl::status absl::statusor
                                        absl::span absl::strings absl::str_format)
wingman_warnings(wingman_sequence)
