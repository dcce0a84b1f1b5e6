# Tests of service/sim: the simulator's geometry against hand computations, its truth and
# rendering (range, bearing, box size, occlusion, exit and re-entry, determinism), the files and
# the command line of wingman-sim (the binary run as a subprocess), and the tracker on a flight.
wingman_test(sim_geometry_test SOURCES geometry_test.cc LIBS wingman_sim)
wingman_test(sim_simulator_test SOURCES simulator_test.cc LIBS wingman_sim)
wingman_test(sim_cli_test SOURCES cli_test.cc LIBS wingman_sim ${OpenCV_LIBS})
add_dependencies(sim_cli_test wingman-sim)
target_compile_definitions(sim_cli_test PRIVATE WINGMAN_SIM_BINARY="$<TARGET_FILE:wingman-sim>")
wingman_test(sim_tracking_test SOURCES tracking_test.cc LIBS wingman_sim wingman_tracker LABELS long)
