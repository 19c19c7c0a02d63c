# `cmake --install`: the library, its public headers, the command-line tools, and a CMake
# package, so that another project can
#   find_package(lidarq REQUIRED)
#   target_link_libraries(app PRIVATE lidarq::lidarq)
# (tests/consumer does, against an installed tree, in the test suite).
include(CMakePackageConfigHelpers)

set(LIDARQ_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/lidarq" CACHE STRING
    "Where the CMake package files go, under the prefix")

install(TARGETS lidarq EXPORT lidarqTargets
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
# The whole folder: a public header added later is installed without an edit here.
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/lidarq"
  DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
  FILES_MATCHING PATTERN "*.hpp")

install(TARGETS lidarq_cli lidarq_monitor_replay lidarq_bench_plot lidarq_evaluate
  RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")

install(EXPORT lidarqTargets NAMESPACE lidarq:: DESTINATION "${LIDARQ_INSTALL_CMAKEDIR}")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/lidarqConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/lidarqConfig.cmake"
  INSTALL_DESTINATION "${LIDARQ_INSTALL_CMAKEDIR}")
# 0.x: a minor version may change the API, so only the same minor version is compatible.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/lidarqConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${PROJECT_BINARY_DIR}/lidarqConfig.cmake"
  "${PROJECT_BINARY_DIR}/lidarqConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/lidarqLzf.cmake"
  DESTINATION "${LIDARQ_INSTALL_CMAKEDIR}")
