include(GoogleTest)

# wingman_test(<name> SOURCES ... LIBS ... [ENVIRONMENT VAR=value] [TEST_PREFIX prefix]
#              [LABELS label...]): one gtest executable, its tests registered with ctest (with one
# environment variable set, if given; with their names prefixed, if given, so that
# `ctest -R <prefix>` selects them; with labels, if given). Label `long`: a whole-flight or
# whole-sequence run of code the other tests cover piece by piece; the ASan preset skips them
# (they take minutes under the sanitizers) and every other configuration runs them.
function(wingman_test name)
  cmake_parse_arguments(T "" "ENVIRONMENT;TEST_PREFIX" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    WINGMAN_DEFAULT_DATA_DIR="${WINGMAN_DEFAULT_DATA_DIR}")
  wingman_warnings(${name})
  set(prefix)
  if(T_TEST_PREFIX)
    set(prefix TEST_PREFIX ${T_TEST_PREFIX})
  endif()
  set(labels)
  if(T_LABELS)
    set(labels LABELS "${T_LABELS}")
  endif()
  if(T_ENVIRONMENT)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${prefix}
                         PROPERTIES TIMEOUT 600 ENVIRONMENT ${T_ENVIRONMENT} ${labels})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${prefix} PROPERTIES TIMEOUT 600 ${labels})
  endif()
endfunction()

add_subdirectory(kernels)
add_subdirectory(tracker)
add_subdirectory(sequence)
add_subdirectory(sim)
if(WINGMAN_BUILD_BENCH)
  add_subdirectory(eval)  # needs the wingman-eval target
endif()
add_subdirectory(tools)
if(WINGMAN_VULKAN)
  add_subdirectory(vulkan)
endif()
add_subdirectory(service)
