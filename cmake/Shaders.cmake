# lidarq_add_shaders(TARGET name SOURCES a.comp b.comp ...)
#
# Compiles each GLSL compute shader to SPIR-V at build time into a header in the build tree
# (`<stem>_spv.h`, a uint32_t array named `<stem>_spv`), with a `.spvasm` disassembly beside it
# for reading when spirv-dis is available. The target is an INTERFACE library whose include
# directory holds the headers, so shaders are embedded in the binary and never loaded by path.
function(lidarq_add_shaders)
  cmake_parse_arguments(ARG "" "TARGET" "SOURCES" ${ARGN})
  set(out_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
  file(MAKE_DIRECTORY "${out_dir}/lidarq_shaders")
  set(headers)
  foreach(src IN LISTS ARG_SOURCES)
    get_filename_component(stem "${src}" NAME_WE)
    get_filename_component(abs "${src}" ABSOLUTE)
    set(header "${out_dir}/lidarq_shaders/${stem}_spv.h")
    set(dep "${out_dir}/lidarq_shaders/${stem}.d")
    set(commands
      COMMAND "${GLSLANG_VALIDATOR}" -V --target-env vulkan1.1 -I${CMAKE_CURRENT_SOURCE_DIR}
              --vn "${stem}_spv" --depfile "${dep}" -o "${header}" "${abs}")
    if(SPIRV_DIS)
      list(APPEND commands
        COMMAND "${GLSLANG_VALIDATOR}" -V --target-env vulkan1.1 -I${CMAKE_CURRENT_SOURCE_DIR}
                -o "${out_dir}/lidarq_shaders/${stem}.spv" "${abs}"
        COMMAND "${SPIRV_DIS}" -o "${out_dir}/lidarq_shaders/${stem}.spvasm"
                "${out_dir}/lidarq_shaders/${stem}.spv")
    endif()
    add_custom_command(OUTPUT "${header}" ${commands}
      DEPENDS "${abs}" DEPFILE "${dep}"
      COMMENT "glslang: ${src} -> ${stem}_spv.h" VERBATIM)
    list(APPEND headers "${header}")
  endforeach()
  add_custom_target(${ARG_TARGET}_compile DEPENDS ${headers})
  add_library(${ARG_TARGET} INTERFACE)
  add_dependencies(${ARG_TARGET} ${ARG_TARGET}_compile)
  target_include_directories(${ARG_TARGET} INTERFACE "${out_dir}" "${CMAKE_CURRENT_SOURCE_DIR}")
endfunction()
