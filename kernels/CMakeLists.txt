# Compute backends: the interface (backend.h, on the kernels' own types of types.h and status.h)
# and the CPU reference implementation. Nothing beyond the C++ library (and, with Vulkan, the
# loader): callers that use OpenCV or abseil convert with kernels/opencv_interop.h and
# kernels/absl_interop.h.
find_package(Threads REQUIRED)
add_library(wingman_kernels
  backend.cc
  batching.cc
  cpu/backend_cpu.cc
  cpu/fft_cpu.cc
  cpu/fhog_cpu.cc
  cpu/histogram_cpu.cc
  cpu/patch_cpu.cc
  cpu/spectral_cpu.cc
  cpu/thread_pool.cc
  window_groups.cc
)
target_include_directories(wingman_kernels PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(wingman_kernels PRIVATE Threads::Threads)
wingman_warnings(wingman_kernels)
# The per-pixel loops (fHOG's branch-free orientation binning, sampling) need -O3's vectorizer;
# wingman-cpu-bench's BM_Fhog measures them (README). Debug builds stay unoptimized.
target_compile_options(wingman_kernels PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
# The FFT is optimized in Debug builds too (the sanitizer preset): unoptimized, its butterflies
# are 4x slower than the cv::dft it replaced, which comes optimized from the system.
set_source_files_properties(cpu/fft_cpu.cc PROPERTIES COMPILE_OPTIONS $<$<CONFIG:Debug>:-O2>)

# The Vulkan compute layer (context, buffers, pipelines, recorder) and its kernels; the shaders
# are compiled in shaders/ and embedded. Not built in the CPU-only mode (WINGMAN_VULKAN=OFF).
if(WINGMAN_VULKAN)
  add_library(wingman_kernels_vulkan
    vulkan/compute.cc
    vulkan/features_vulkan.cc
    vulkan/fft_vulkan.cc
    vulkan/response_vulkan.cc
    vulkan/spectral_vulkan.cc
    vulkan/vulkan_context.cc
  )
  target_include_directories(wingman_kernels_vulkan PUBLIC ${CMAKE_SOURCE_DIR})
  # Nothing beyond the Vulkan loader (tests/vulkan: vulkan_layer_links_only_vulkan): errors,
  # spans and messages are the layer's own (vulkan/status.h).
  target_link_libraries(wingman_kernels_vulkan PUBLIC Vulkan::Vulkan PRIVATE wingman_shaders)
  wingman_warnings(wingman_kernels_vulkan)
endif()

# The Vulkan backend (kernels::Backend on the kernels above) joins the backends library, which
# owns the OpenCV-facing interface; CreateBackend can then choose it.
if(WINGMAN_VULKAN)
  target_sources(wingman_kernels PRIVATE vulkan/backend_vulkan.cc)
  target_link_libraries(wingman_kernels PRIVATE wingman_kernels_vulkan)
  target_compile_definitions(wingman_kernels PRIVATE WINGMAN_HAVE_VULKAN=1)
endif()
