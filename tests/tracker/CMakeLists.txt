# Tests of tracker/: the API contract (options, errors), tracking on generated scenes (motion,
# scale, borders, tiny and huge boxes), loss handling, and accuracy regressions on the built-in
# synthetic sequences and the dev set.
wingman_test(tracker_api_test SOURCES tracker_api_test.cc
             LIBS wingman_tracker GTest::gmock)
wingman_test(tracker_motion_test SOURCES tracker_motion_test.cc
             LIBS wingman_tracker)
wingman_test(tracker_lost_test SOURCES tracker_lost_test.cc
             LIBS wingman_tracker)
wingman_test(tracker_regression_test SOURCES tracker_regression_test.cc
             LIBS wingman_tracker wingman_sequence)
wingman_test(tracker_kalman_test SOURCES kalman_test.cc LIBS wingman_tracker)
wingman_test(tracker_longterm_helpers_test SOURCES longterm_test.cc LIBS wingman_tracker)
wingman_test(tracker_longterm_test SOURCES tracker_longterm_test.cc
             LIBS wingman_tracker wingman_sequence)
wingman_test(tracker_detector_test SOURCES detector_test.cc
             LIBS wingman_tracker wingman_sequence wingman_detector_proto)
wingman_test(tracker_redetect_test SOURCES tracker_redetect_test.cc LIBS wingman_tracker)
wingman_test(tracker_batching_test SOURCES batching_test.cc LIBS wingman_tracker wingman_sequence)
wingman_test(tracker_moving_blobs_test SOURCES moving_blobs_test.cc LIBS wingman_tracker)
wingman_test(tracker_motion_acquire_test SOURCES motion_acquire_test.cc LIBS wingman_tracker)
