# Tests of the compute kernels against references (hand computations, a transcription of
# voc-release5, OpenCV) and of the CPU backend's contract.
wingman_test(kernels_fhog_test SOURCES fhog_test.cc fhog_reference.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_fft_test SOURCES fft_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_spectral_test SOURCES spectral_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_patch_test SOURCES patch_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_backend_test SOURCES backend_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_histogram_test SOURCES histogram_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_window_groups_test SOURCES window_groups_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
wingman_test(kernels_thread_pool_test SOURCES thread_pool_test.cc LIBS wingman_kernels)
wingman_test(kernels_types_test SOURCES types_test.cc LIBS wingman_kernels ${OpenCV_LIBS})
add_test(NAME kernels_include_only_own
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/kernels_includes.cmake)
set_tests_properties(kernels_include_only_own PROPERTIES TIMEOUT 60)
