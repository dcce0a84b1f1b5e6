# Tests of the Vulkan compute layer and kernels (only with WINGMAN_VULKAN). They run on whatever
# Vulkan device exists (lavapipe without a GPU) with the validation layer on, and skip with a
# message where there is none.

# Every compiled shader module passes spirv-val.
get_property(shader_names GLOBAL PROPERTY WINGMAN_SHADER_NAMES)
get_property(shader_dir GLOBAL PROPERTY WINGMAN_SHADER_DIR)
foreach(shader IN LISTS shader_names)
  add_test(NAME shader_spirv_val.${shader}
           COMMAND ${WINGMAN_SPIRV_VAL} --target-env vulkan1.1 ${shader_dir}/${shader}.spv)
endforeach()

wingman_test(vulkan_compute_test SOURCES compute_test.cc
             LIBS wingman_kernels_vulkan ENVIRONMENT WINGMAN_VK_VALIDATION=1)
wingman_test(vulkan_response_test SOURCES response_vulkan_test.cc
             LIBS wingman_kernels_vulkan wingman_kernels ${OpenCV_LIBS} ENVIRONMENT WINGMAN_VK_VALIDATION=1)
wingman_test(vulkan_fft_test SOURCES fft_vulkan_test.cc
             LIBS wingman_kernels_vulkan wingman_kernels ${OpenCV_LIBS} ENVIRONMENT WINGMAN_VK_VALIDATION=1)
wingman_test(vulkan_spectral_test SOURCES spectral_vulkan_test.cc
             LIBS wingman_kernels_vulkan wingman_kernels ${OpenCV_LIBS} ENVIRONMENT WINGMAN_VK_VALIDATION=1)
wingman_test(vulkan_features_test SOURCES features_vulkan_test.cc
             LIBS wingman_kernels_vulkan wingman_kernels wingman_sequence
             ENVIRONMENT WINGMAN_VK_VALIDATION=1 TEST_PREFIX vulkan_features.)

wingman_test(vulkan_backend_test SOURCES backend_vulkan_test.cc
             LIBS wingman_kernels wingman_kernels_vulkan wingman_tracker wingman_sequence
             ENVIRONMENT WINGMAN_VK_VALIDATION=1)
# Only the libraries it calls (no image codecs and their dependency tree): bench/gpu_bundle.sh
# carries it to GPU machines without OpenCV.
target_link_options(vulkan_backend_test PRIVATE -Wl,--as-needed)
wingman_test(vulkan_tracker_parity_test SOURCES tracker_parity_test.cc
             LIBS wingman_kernels wingman_kernels_vulkan wingman_tracker wingman_sequence
             ENVIRONMENT WINGMAN_VK_VALIDATION=1 LABELS long)
# The backend's parity tests again with staging forced (WINGMAN_VK_FORCE_STAGING=1: device
# buffers unmapped even where, as on lavapipe, their memory is host-visible), so that every host
# access of a device buffer takes the staging path of a discrete GPU; ctest names staging.<test>.
# The second variable goes in ENVIRONMENT_MODIFICATION: gtest_discover_tests would split a list
# value of ENVIRONMENT into separate arguments.
gtest_discover_tests(vulkan_backend_test DISCOVERY_TIMEOUT 60 TEST_PREFIX staging.
                     PROPERTIES TIMEOUT 600 ENVIRONMENT WINGMAN_VK_VALIDATION=1
                     ENVIRONMENT_MODIFICATION WINGMAN_VK_FORCE_STAGING=set:1)
gtest_discover_tests(vulkan_tracker_parity_test DISCOVERY_TIMEOUT 60 TEST_PREFIX staging.
                     PROPERTIES TIMEOUT 600 ENVIRONMENT WINGMAN_VK_VALIDATION=1
                     ENVIRONMENT_MODIFICATION WINGMAN_VK_FORCE_STAGING=set:1 LABELS long)
# Device buffers and the host transfers that reach them, with and without staging.
wingman_test(vulkan_staging_test SOURCES staging_test.cc
             LIBS wingman_kernels wingman_kernels_vulkan ${OpenCV_LIBS} ENVIRONMENT WINGMAN_VK_VALIDATION=1)

# No driver: context creation must fail with UNAVAILABLE, not crash. A plain add_test (not
# discovered) so that the loader sees the variables from the start.
add_executable(vulkan_no_device_test no_device_test.cc)
target_link_libraries(vulkan_no_device_test PRIVATE wingman_kernels wingman_kernels_vulkan GTest::gtest
                                                    GTest::gtest_main)
wingman_warnings(vulkan_no_device_test)
add_test(NAME vulkan_no_device_test COMMAND vulkan_no_device_test)
set_tests_properties(vulkan_no_device_test PROPERTIES
  ENVIRONMENT "VK_ICD_FILENAMES=/nonexistent;VK_DRIVER_FILES=/nonexistent;WINGMAN_VK_VALIDATION=1"
  TIMEOUT 120)

# The layer needs only the Vulkan loader: a program linked to wingman_kernels_vulkan alone (no
# gtest, OpenCV or abseil) runs an FFT round trip on the device (77: none, skipped), and ldd finds
# nothing in it beyond the Vulkan loader and the C/C++ runtime.
add_executable(vulkan_layer_selfcheck vulkan_layer_selfcheck.cc)
target_link_libraries(vulkan_layer_selfcheck PRIVATE wingman_kernels_vulkan)
wingman_warnings(vulkan_layer_selfcheck)
add_test(NAME vulkan_layer_selfcheck COMMAND vulkan_layer_selfcheck)
set_tests_properties(vulkan_layer_selfcheck PROPERTIES
  ENVIRONMENT WINGMAN_VK_VALIDATION=1 SKIP_RETURN_CODE 77 TIMEOUT 120)
set(sanitizer_runtimes)
if(WINGMAN_SANITIZE)
  set(sanitizer_runtimes -DALLOW=libasan|libubsan)
endif()
add_test(NAME vulkan_layer_links_only_vulkan
         COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:vulkan_layer_selfcheck>
                 ${sanitizer_runtimes} -P ${CMAKE_CURRENT_SOURCE_DIR}/vulkan_layer_ldd.cmake)
set_tests_properties(vulkan_layer_links_only_vulkan PROPERTIES TIMEOUT 60)

# The kernel benchmark needs nothing beyond the Vulkan loader either: the kernels library (backend
# interface, CPU backend, Vulkan backend) has no OpenCV, abseil or gRPC, so the binary runs on a
# GPU machine where only a Vulkan driver is installed.
if(TARGET wingman-kernel-bench)
  add_test(NAME kernel_bench_links_only_vulkan
           COMMAND ${CMAKE_COMMAND} -DBINARY=$<TARGET_FILE:wingman-kernel-bench>
                   ${sanitizer_runtimes} -P ${CMAKE_CURRENT_SOURCE_DIR}/vulkan_layer_ldd.cmake)
  set_tests_properties(kernel_bench_links_only_vulkan PROPERTIES TIMEOUT 60)
endif()

# The kernel benchmark runs end to end (one small size, short budget) and writes its CSV.
if(TARGET wingman-kernel-bench)
  add_test(NAME kernel_bench_smoke
           COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:wingman-kernel-bench>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/kernel_bench_smoke.csv
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/kernel_bench_smoke.cmake)
  set_tests_properties(kernel_bench_smoke PROPERTIES TIMEOUT 300 LABELS long
                       ENVIRONMENT WINGMAN_VK_VALIDATION=0)
endif()

if(TARGET wingman-kernel-bench)
  # bench/gpu_bundle.sh --check: the GPU-machine bundle (benchmark + parity tests + every library
  # they load, the C runtime and the loaders included) is self-contained and runs.
  add_test(NAME gpu_bundle
           COMMAND bash ${CMAKE_SOURCE_DIR}/bench/gpu_bundle.sh --check ${CMAKE_BINARY_DIR}
                   ${CMAKE_BINARY_DIR}/gpu-bundle-check)
  set_tests_properties(gpu_bundle PROPERTIES TIMEOUT 300 LABELS long)
endif()
