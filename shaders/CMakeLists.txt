# GLSL compute shaders, compiled at build time to SPIR-V (Vulkan 1.1) and embedded in the library
# as C arrays: <build>/shaders/<name>.h defines `const uint32_t <name>_spv[]`. The .spv files are
# written beside them and checked by spirv-val in ctest (tests/vulkan).
set(WINGMAN_SHADER_DIR ${CMAKE_BINARY_DIR}/shaders)
file(MAKE_DIRECTORY ${WINGMAN_SHADER_DIR})

set(WINGMAN_SHADERS
  correlate
  crop_cells
  fft
  fhog_features
  fhog_gradient
  fhog_histogram
  peak
  sample
  scale_follow
  scale_peak
  scale_transform
  unpack_pairs
  update
)

set(headers)
set(spvs)
foreach(name IN LISTS WINGMAN_SHADERS)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.comp)
  set(header ${WINGMAN_SHADER_DIR}/${name}.h)
  set(spv ${WINGMAN_SHADER_DIR}/${name}.spv)
  add_custom_command(
    OUTPUT ${header} ${spv}
    COMMAND ${WINGMAN_GLSLANG_VALIDATOR} -V --target-env vulkan1.1 --vn ${name}_spv
            -o ${header} ${src}
    COMMAND ${WINGMAN_GLSLANG_VALIDATOR} -V --target-env vulkan1.1 -o ${spv} ${src}
    DEPENDS ${src}
    COMMENT "Compiling compute shader ${name}.comp"
    VERBATIM)
  list(APPEND headers ${header})
  list(APPEND spvs ${spv})
endforeach()

add_custom_target(wingman_shaders_compile DEPENDS ${headers} ${spvs})

# Link this to get the generated headers: #include "shaders/<name>.h".
add_library(wingman_shaders INTERFACE)
target_include_directories(wingman_shaders INTERFACE ${CMAKE_BINARY_DIR})
add_dependencies(wingman_shaders wingman_shaders_compile)

set_property(GLOBAL PROPERTY WINGMAN_SHADER_NAMES ${WINGMAN_SHADERS})
set_property(GLOBAL PROPERTY WINGMAN_SHADER_DIR ${WINGMAN_SHADER_DIR})
