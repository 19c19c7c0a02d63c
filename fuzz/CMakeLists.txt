# libFuzzer targets, one per reader and one for the metric (README.md). Configure with clang and
# the sanitizers: tools/fuzz.sh does
#   cmake -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DLIDARQ_FUZZ=ON -DLIDARQ_SANITIZE=ON
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LIDARQ_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()

# Coverage feedback from the library too, not only from the targets' own few lines.
target_compile_options(lidarq PRIVATE -fsanitize=fuzzer-no-link)

set(LIDARQ_FUZZ_TARGETS pcd ply bin csv npy label elevations metric pointcloud2 ros1_bag mcap
  rosbag2 capture velodyne ouster)
foreach(name IN LISTS LIDARQ_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  # Internal headers: the cpu scorer's factory (src/cpu) for the metric target.
  target_include_directories(fuzz_${name} PRIVATE "${CMAKE_SOURCE_DIR}/src")
  target_link_libraries(fuzz_${name} PRIVATE lidarq)
endforeach()

# The ROS recordings' seeds come from the tests' spec-following writers (no python3-rosbag
# call: write_ros1_bags is not used here).
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
add_executable(fuzz_make_seeds make_seeds.cpp "${CMAKE_SOURCE_DIR}/tests/support/ros_writers.cpp")
target_include_directories(fuzz_make_seeds PRIVATE "${CMAKE_SOURCE_DIR}/src" "${CMAKE_SOURCE_DIR}/tests")
target_compile_definitions(fuzz_make_seeds PRIVATE LIDARQ_ROS1_WRITER="")
target_link_libraries(fuzz_make_seeds PRIVATE lidarq fmt::fmt ZLIB::ZLIB SQLite::SQLite3
                                               PkgConfig::LIDARQ_LZ4 PkgConfig::LIDARQ_ZSTD)
