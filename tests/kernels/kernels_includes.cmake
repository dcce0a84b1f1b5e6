# ctest kernels_include_only_own: no source of the kernels library includes OpenCV, abseil or
# gRPC; only the two bridges for callers (kernels/opencv_interop.h, kernels/absl_interop.h) may.
# (kernel_bench_links_only_vulkan checks the linked libraries; this also catches a header-only
# use, which links nothing.) SOURCE_DIR: the repository root.
file(GLOB_RECURSE sources RELATIVE ${SOURCE_DIR} ${SOURCE_DIR}/kernels/*.h ${SOURCE_DIR}/kernels/*.cc)
set(bad)
foreach(source IN LISTS sources)
  if(source MATCHES "_interop\\.h$")
    continue()
  endif()
  file(STRINGS ${SOURCE_DIR}/${source} lines REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"](opencv2|absl|grpc|grpcpp|google)/")
  foreach(line IN LISTS lines)
    list(APPEND bad "${source}: ${line}")
  endforeach()
endforeach()
list(LENGTH sources count)
if(bad)
  list(JOIN bad "\n  " bad)
  message(FATAL_ERROR "the kernels library includes foreign headers:\n  ${bad}")
endif()
message(STATUS "${count} kernels sources include no OpenCV, abseil or gRPC header")
