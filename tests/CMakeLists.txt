include(GoogleTest)

# wingman_test(<name> SOURCES ... LIBS ... [ENVIRONMENT VAR=value]): one gtest executable, its
# tests registered with ctest (with one environment variable set, if given).
function(wingman_test name)
  cmake_parse_arguments(T "" "ENVIRONMENT" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    WINGMAN_DEFAULT_DATA_DIR="${WINGMAN_DEFAULT_DATA_DIR}")
  wingman_warnings(${name})
  if(T_ENVIRONMENT)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                         PROPERTIES TIMEOUT 600 ENVIRONMENT ${T_ENVIRONMENT})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

add_subdirectory(kernels)
add_subdirectory(tracker)
add_subdirectory(sequence)
if(WINGMAN_BUILD_BENCH)
  add_subdirectory(eval)  # needs the wingman-eval target
endif()
add_subdirectory(tools)
if(WINGMAN_VULKAN)
  add_subdirectory(vulkan)
endif()
add_subdirectory(service)
