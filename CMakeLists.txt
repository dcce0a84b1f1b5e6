cmake_minimum_required(VERSION 3.25)
project(wingman VERSION 0.1.0 LANGUAGES CXX)

# wingman: a perception service that tracks a leader UAV in a follower's camera video.
# Layout: kernels/ (compute backends), proto/ (gRPC API), service/ (tracker, sequences, geometry,
# daemon), client/ (client library, CLI), bench/ (evaluation, benchmarks), tests/. See docs/architecture.md.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Every executable lands in <build>/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(WINGMAN_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WINGMAN_BUILD_TESTS "Build the test suite" ON)
option(WINGMAN_BUILD_BENCH "Build the evaluation tool and benchmarks" ON)
# The Vulkan compute backend (kernels/vulkan, shaders/). OFF is the CPU-only mode: the project
# then needs no Vulkan package at all (no loader, headers, shader compiler or SPIR-V tools).
option(WINGMAN_VULKAN "Build the Vulkan compute backend and its shaders" ON)

include(cmake/WingmanWarnings.cmake)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video tracking calib3d)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(absl CONFIG REQUIRED)
find_package(Threads REQUIRED)
# The gRPC daemon, its API and the client (proto/, service/daemon, client/).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(WINGMAN_PROTOC protoc REQUIRED)
find_program(WINGMAN_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
if(WINGMAN_VULKAN)
  find_package(Vulkan REQUIRED)
  find_program(WINGMAN_GLSLANG_VALIDATOR glslangValidator REQUIRED)
  find_program(WINGMAN_SPIRV_VAL spirv-val REQUIRED)
endif()

if(WINGMAN_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Where the dev set lives unless a test or tool is told otherwise.
set(WINGMAN_DEFAULT_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data/sequences" CACHE PATH
    "Directory with OTB-layout sequences used by data-dependent tests")

if(WINGMAN_VULKAN)
  add_subdirectory(shaders)
endif()
add_subdirectory(kernels)
add_subdirectory(proto)
add_subdirectory(service)
add_subdirectory(client)
add_subdirectory(examples)
if(WINGMAN_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(WINGMAN_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
