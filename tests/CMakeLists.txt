include(GoogleTest)

# wingman_test(<name> SOURCES ... LIBS ...): one gtest executable, registered with ctest.
function(wingman_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    WINGMAN_DEFAULT_DATA_DIR="${WINGMAN_DEFAULT_DATA_DIR}")
  wingman_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(kernels)
add_subdirectory(tracker)
add_subdirectory(sequence)
add_subdirectory(eval)
add_subdirectory(tools)
