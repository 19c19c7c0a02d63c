# One GoogleTest binary per tests/test_*.cpp, each test registered with ctest. Tests run on
# lavapipe with validation layers (see tests/test_env.hpp); real frames come from
# LIDARQ_DATA_DIR and tests that need them skip with the reason when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB LIDARQ_TEST_SUPPORT CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp")
add_library(lidarq_test_support STATIC ${LIDARQ_TEST_SUPPORT})
# Tests reach internal headers (src/...) for tuning knobs and device-time accessors.
target_include_directories(lidarq_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_SOURCE_DIR}/src")
target_compile_definitions(lidarq_test_support PUBLIC
  LIDARQ_DATA_DIR="${LIDARQ_DATA_DIR}"
  LIDARQ_CLI="$<TARGET_FILE:lidarq_cli>")
target_link_libraries(lidarq_test_support PUBLIC lidarq GTest::gtest)
# The ROS recordings' test writers (support/ros_writers.*): MCAP chunks, CRCs, rosbag2's
# SQLite, and python3-rosbag for ROS 1 bags.
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
target_link_libraries(lidarq_test_support PUBLIC fmt::fmt nlohmann_json::nlohmann_json ZLIB::ZLIB SQLite::SQLite3
                                                 PkgConfig::LIDARQ_LZ4 PkgConfig::LIDARQ_ZSTD)
target_compile_definitions(lidarq_test_support PUBLIC
  LIDARQ_ROS1_WRITER="${CMAKE_CURRENT_SOURCE_DIR}/support/write_ros1_bag.py"
  LIDARQ_TEST_CACHE_DIR="${CMAKE_BINARY_DIR}/test-cache")

set(LIDARQ_TEST_ENV
  "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"
  "MESA_SHADER_CACHE_DISABLE=true"
  "LIDARQ_VALIDATION=1")

file(GLOB LIDARQ_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp")
foreach(src IN LISTS LIDARQ_TESTS)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE lidarq_test_support GTest::gtest_main)
  # Tests run the tools, which are built beside lidarq (test::run_tool).
  add_dependencies(${name} lidarq_cli lidarq_monitor_replay lidarq_bench_plot)
  gtest_discover_tests(${name}
    PROPERTIES ENVIRONMENT "${LIDARQ_TEST_ENV}"
    DISCOVERY_TIMEOUT 60)
endforeach()

# A project outside this build that finds the installed package (tests/consumer): install into
# a prefix under the build tree, build the consumer against it with this build's compiler and
# flags, run it. It installs what the whole build makes, so run it after a full build.
add_test(NAME Consumer.find_package
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${CMAKE_BINARY_DIR}"
    "-DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer"
    "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer"
    "-DCXX=${CMAKE_CXX_COMPILER}"
    "-DCXX_FLAGS=${CMAKE_CXX_FLAGS}"
    "-DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
    "-DBUILD_TYPE=${CMAKE_BUILD_TYPE}"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake")

# test_scan_progress and test_scan_prefetch check scan's progress line and reader threads
# (tools/lidarq/scan_progress.*, scan_prefetch.*) directly.
target_link_libraries(test_scan_progress PRIVATE lidarq_cli_lib)
target_link_libraries(test_scan_prefetch PRIVATE lidarq_cli_lib)

# test_frame_reader, test_udp_reassembly, test_capture, test_bag_recycling and test_monitor
# count allocations with the benchmark's replacement operator new.
foreach(counted test_frame_reader test_udp_reassembly test_capture test_bag_recycling test_monitor)
  target_sources(${counted} PRIVATE "${CMAKE_SOURCE_DIR}/bench/alloc_counter.cpp")
  target_include_directories(${counted} PRIVATE "${CMAKE_SOURCE_DIR}")
endforeach()

# test_backends_agree checks the cpu backend's band tables and the Vulkan frame plan directly:
# their headers need Eigen and the shaders' shared constants (shader_config.h).
target_link_libraries(test_backends_agree PRIVATE Eigen3::Eigen lidarq_shaders)
