# Examples of the service's clients: a planner process asking for follow waypoints (C++); the
# Python example (examples/python) uses stubs generated into <build>/python by proto/.
add_executable(wingman-planner-example planner/planner_main.cc)
target_link_libraries(wingman-planner-example PRIVATE wingman_client Eigen3::Eigen)
wingman_warnings(wingman-planner-example)
