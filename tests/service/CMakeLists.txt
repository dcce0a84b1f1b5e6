# Tests of the service: geometry (hand-computed range/bearing, transforms, calibration files,
# follow points, fusion), the daemon's frame decoding, the gRPC API against an in-process
# server and the real wingmand binary, and end-to-end range/bearing accuracy on a rendered flight.
wingman_test(service_geometry_test SOURCES geometry_test.cc LIBS wingman_geometry)
wingman_test(service_server_test SOURCES server_test.cc
             LIBS wingman_daemon wingman_client wingman_sequence absl::strings)
wingman_test(service_wingmand_binary_test SOURCES wingmand_binary_test.cc
             LIBS wingman_client wingman_sequence absl::strings)
add_dependencies(service_wingmand_binary_test wingmand wingman-cli)
target_compile_definitions(service_wingmand_binary_test PRIVATE
  WINGMAND_BINARY="$<TARGET_FILE:wingmand>" WINGMAN_CLI_BINARY="$<TARGET_FILE:wingman-cli>"
  WINGMAN_PY_EXAMPLE="${CMAKE_SOURCE_DIR}/examples/python/wingman_example.py"
  WINGMAN_PY_STUBS="${CMAKE_BINARY_DIR}/python")
if(TARGET wingman_python_stubs)
  add_dependencies(service_wingmand_binary_test wingman_python_stubs)
endif()
wingman_test(service_frame_decode_test SOURCES frame_decode_test.cc LIBS wingman_daemon absl::strings)
wingman_test(service_accuracy_test SOURCES accuracy_test.cc LIBS wingman_daemon wingman_client)
wingman_test(service_sim_flight_test SOURCES sim_flight_test.cc
             LIBS wingman_daemon wingman_client wingman_sim Eigen3::Eigen)
wingman_test(service_scheduling_test SOURCES scheduling_test.cc LIBS wingman_daemon)
wingman_test(service_camera_select_test SOURCES camera_select_test.cc LIBS wingman_daemon)
wingman_test(service_dual_camera_test SOURCES dual_camera_test.cc
             LIBS wingman_daemon wingman_client wingman_sim wingman_sequence)
wingman_test(service_source_test SOURCES source_test.cc
             LIBS wingman_daemon wingman_client wingman_sequence absl::str_format)
wingman_test(service_detector_session_test SOURCES detector_session_test.cc
             LIBS wingman_daemon wingman_client wingman_sequence wingman_kernels)

# The service benchmark runs end to end (camera processes, queries) on a short budget.
if(TARGET wingman-service-bench)
  add_test(NAME service_bench_smoke
           COMMAND wingman-service-bench --frames 10 --queries 40 --sessions 2)
  set_tests_properties(service_bench_smoke PROPERTIES TIMEOUT 300 LABELS long)
endif()
