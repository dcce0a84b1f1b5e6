# Examples of the service's clients: a planner process asking for follow waypoints (C++); the
# Python example (examples/python) uses stubs generated into <build>/python by proto/.
# The flight report (truth files, measures, plot) is a library so that tests/examples check it.
add_library(wingman_flight_report STATIC planner/flight_report.cc)
target_include_directories(wingman_flight_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wingman_flight_report PUBLIC absl::status absl::statusor absl::strings
                      absl::str_format Eigen3::Eigen ${OpenCV_LIBS})
wingman_warnings(wingman_flight_report)

add_executable(wingman-planner-example planner/planner_main.cc)
target_link_libraries(wingman-planner-example PRIVATE wingman_client wingman_flight_report
                      Eigen3::Eigen)
wingman_warnings(wingman-planner-example)
