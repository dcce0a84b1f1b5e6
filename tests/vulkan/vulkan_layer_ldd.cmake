# ctest vulkan_layer_links_only_vulkan and kernel_bench_links_only_vulkan: the shared libraries
# BINARY loads (ldd, transitively) are only the Vulkan loader and the C/C++ runtime; anything
# else (abseil, OpenCV, TBB, protobuf, gRPC, ...) fails. BINARY is vulkan_layer_selfcheck (the
# Vulkan compute layer alone) or wingman-kernel-bench (the whole kernels library).
# ALLOW: more library names, a regular expression (the sanitizer runtimes in the asan preset).
set(allowed "linux-vdso|ld-linux[-_a-z0-9]*|libc|libm|libgcc_s|libstdc\\+\\+|libvulkan")
if(ALLOW)
  string(APPEND allowed "|${ALLOW}")
endif()
execute_process(COMMAND ldd ${BINARY} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ldd ${BINARY} failed (${rc}):\n${out}${err}")
endif()
# Lines: "libfoo.so.1 => /path/libfoo.so.1 (0x...)", "/lib64/ld-linux-x86-64.so.2 (0x...)",
# "linux-vdso.so.1 (0x...)", "libbar.so.2 => not found".
string(REPLACE "\n" ";" lines "${out}")
set(others)
foreach(line IN LISTS lines)
  string(STRIP "${line}" line)
  if(line STREQUAL "")
    continue()
  endif()
  string(REGEX MATCH "^[^ ]+" library "${line}")
  get_filename_component(name "${library}" NAME)
  if(NOT name MATCHES "^(${allowed})\\.so")
    list(APPEND others "${line}")
  endif()
endforeach()
if(others)
  list(JOIN others "\n  " others)
  message(FATAL_ERROR "${BINARY} loads libraries beyond the Vulkan loader and the C/C++ runtime:\n"
                      "  ${others}\nldd:\n${out}")
endif()
message(STATUS "${BINARY} loads only the Vulkan loader and the C/C++ runtime:\n${out}")
