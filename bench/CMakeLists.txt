find_package(benchmark REQUIRED)
file(GLOB LIDARQ_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
if(LIDARQ_BENCH_SOURCES)
  add_executable(lidarq_bench ${LIDARQ_BENCH_SOURCES})
  set_target_properties(lidarq_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
  target_compile_definitions(lidarq_bench PRIVATE LIDARQ_DATA_DIR="${LIDARQ_DATA_DIR}")
  # src/ for the cpu scorer's thread pool, which the GEMM ceiling (sgemm_probe) runs on.
  target_include_directories(lidarq_bench PRIVATE "${CMAKE_SOURCE_DIR}/src")
  target_link_libraries(lidarq_bench PRIVATE lidarq benchmark::benchmark Eigen3::Eigen fmt::fmt)
  # decode/bag-* writes its recordings with the tests' writers (bag_decode.cpp).
  find_package(ZLIB REQUIRED)
  find_package(SQLite3 REQUIRED)
  target_sources(lidarq_bench PRIVATE "${CMAKE_SOURCE_DIR}/tests/support/ros_writers.cpp")
  target_include_directories(lidarq_bench PRIVATE "${CMAKE_SOURCE_DIR}/tests")
  target_compile_definitions(lidarq_bench PRIVATE
    LIDARQ_ROS1_WRITER="${CMAKE_SOURCE_DIR}/tests/support/write_ros1_bag.py")
  target_link_libraries(lidarq_bench PRIVATE ZLIB::ZLIB SQLite::SQLite3 PkgConfig::LIDARQ_LZ4
                                             PkgConfig::LIDARQ_ZSTD)
endif()
