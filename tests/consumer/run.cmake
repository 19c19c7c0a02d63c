# ctest's Consumer.find_package: installs this build into a prefix under the build tree, checks
# the installed CLI runs, then configures, builds and runs tests/consumer against the
# installation alone (CMAKE_PREFIX_PATH), as another project would.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DCXX=... -DBUILD_TYPE=...
#         [-DCXX_FLAGS=...] [-DLAUNCHER=...] -P run.cmake
foreach(var BUILD_DIR SOURCE_DIR WORK_DIR CXX BUILD_TYPE)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run.cmake: -D${var}= is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " command)
    message(FATAL_ERROR "failed (${rc}): ${command}\n${out}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(prefix "${WORK_DIR}/prefix")
file(REMOVE_RECURSE "${WORK_DIR}")
run("${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")

# What a user gets: headers, the library, the package, the tools.
foreach(pattern include/lidarq/scorer.hpp include/lidarq/quote_bytes.hpp lib*/liblidarq.a
                lib*/cmake/lidarq/lidarqConfig.cmake lib*/cmake/lidarq/lidarqConfigVersion.cmake
                bin/lidarq bin/lidarq-monitor-replay bin/lidarq-evaluate)
  file(GLOB found "${prefix}/${pattern}")
  if(NOT found)
    message(FATAL_ERROR "the installation has no ${pattern}")
  endif()
endforeach()
run("${prefix}/bin/lidarq" --version)
message(STATUS "installed lidarq --version: ${run_output}")

set(launcher)
if(LAUNCHER)
  set(launcher "-DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER}")
endif()
run("${CMAKE_COMMAND}" -S "${SOURCE_DIR}" -B "${WORK_DIR}/build"
    "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX}"
    "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}" "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}" ${launcher}
    # Only the installation: not this build tree's package registry or lidarq_DIR.
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run("${CMAKE_COMMAND}" --build "${WORK_DIR}/build")
run("${WORK_DIR}/build/lidarq_consumer")
message(STATUS "${run_output}")
