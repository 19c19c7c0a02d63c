# Every kernel that reduces across a workgroup is built twice: with subgroup arithmetic
# (`<kernel>_subgroup`) and with a shared-memory tree (`<kernel>_shared`) for devices whose
# compute stage lacks subgroup arithmetic. Two modules rather than a specialization constant,
# because a module that merely declares GroupNonUniformArithmetic is invalid on such devices.
# The kernels live in <kernel>.glsl; the variant wrappers are generated into the build tree.
set(LIDARQ_REDUCING_KERNELS cell_stats cell_pairs cell_finish frame_score)
set(variant_dir "${CMAKE_CURRENT_BINARY_DIR}/variants")
set(variant_sources)
foreach(kernel IN LISTS LIDARQ_REDUCING_KERNELS)
  foreach(variant subgroup shared)
    if(variant STREQUAL "subgroup")
      set(prologue "#define LIDARQ_SUBGROUP_REDUCE 1\n#extension GL_KHR_shader_subgroup_basic : require\n#extension GL_KHR_shader_subgroup_arithmetic : require\n")
    else()
      set(prologue "#define LIDARQ_SUBGROUP_REDUCE 0\n")
    endif()
    set(wrapper "${variant_dir}/${kernel}_${variant}.comp")
    file(CONFIGURE OUTPUT "${wrapper}" CONTENT
      "#version 450\n#extension GL_GOOGLE_include_directive : require\n${prologue}#include \"${kernel}.glsl\"\n"
      @ONLY)
    list(APPEND variant_sources "${wrapper}")
  endforeach()
endforeach()

# Kernels without variants, if any, are plain .comp files here.
file(GLOB LIDARQ_SHADER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.comp")
lidarq_add_shaders(TARGET lidarq_shaders SOURCES ${LIDARQ_SHADER_SOURCES} ${variant_sources})
