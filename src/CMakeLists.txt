# The lidarq library: core (projection, metric, reference scorer), io (one reader per format)
# and vulkan (RAII handles, device selection, the Vulkan scorer). Files are picked up by folder,
# so adding a source file needs no edit here.
file(GLOB_RECURSE LIDARQ_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/vulkan/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/cpu/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/monitor/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/plot/*.cpp")
add_library(lidarq STATIC ${LIDARQ_SOURCES})
# The name a project using the installed package links (lidarqConfig.cmake), usable here too.
add_library(lidarq::lidarq ALIAS lidarq)
target_include_directories(lidarq
  PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
         "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
# The public headers need only the standard library; everything else is an implementation
# detail. PRIVATE libraries of a static library still reach its users' link line (as
# $<LINK_ONLY:...>), so the installed package finds Vulkan, fmt, PNG and LZF again; Eigen and
# the shader headers are needed only to compile the library and stay in the build tree.
target_link_libraries(lidarq
  PUBLIC Threads::Threads
  PRIVATE Vulkan::Vulkan fmt::fmt "$<BUILD_INTERFACE:Eigen3::Eigen>"
          "$<BUILD_INTERFACE:nlohmann_json::nlohmann_json>" "$<BUILD_INTERFACE:lidarq_shaders>")
lidarq_warnings(lidarq -Wpedantic)
# An instrumented library needs the sanitizer runtimes wherever it is linked (the installed
# package included), not only in this build, where add_link_options gives them.
if(LIDARQ_SANITIZE)
  target_link_options(lidarq INTERFACE -fsanitize=address,undefined)
endif()
# lidarq_version() and every record's "lidarq_version": the project version of CMakeLists.txt
# (on the one file that needs it, so a version bump recompiles only that file).
set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/core/frame_setup.cpp"
  PROPERTIES COMPILE_DEFINITIONS "LIDARQ_VERSION=\"${PROJECT_VERSION}\"")

# The projection's definition is double arithmetic in source order, and its fast path must
# reproduce it bit for bit: no fused multiply-add may change a range in its last bit.
set_source_files_properties(
  "${CMAKE_CURRENT_SOURCE_DIR}/core/projection.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/core/ring_projection.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/core/fast_projection.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/core/projector.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/vulkan/point_projection.cpp"
  PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

# The cpu backend's float GEMMs run about 2.7x faster with AVX2 and FMA than with x86-64's SSE2
# baseline. Only where the build host runs them (tests and benchmarks run where they are
# built; LIDARQ_AVX2=OFF for binaries meant for other machines). PUBLIC because every
# translation unit that includes Eigen must agree: its inline allocator and packet code differ
# with the flags, and a mix would violate the one-definition rule.
option(LIDARQ_AVX2 "Compile with -mavx2 -mfma when the build host supports them" ON)
if(LIDARQ_AVX2)
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-mavx2 -mfma")
  check_cxx_source_runs([[
    int main() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? 0 : 1; }
  ]] LIDARQ_HOST_HAS_AVX2)
  unset(CMAKE_REQUIRED_FLAGS)
  if(LIDARQ_HOST_HAS_AVX2)
    target_compile_options(lidarq PUBLIC -mavx2 -mfma)
  endif()
endif()

# libpng, for the pictures of src/plot (Debian: libpng-dev).
find_package(PNG REQUIRED)
target_link_libraries(lidarq PRIVATE PNG::PNG)

# LZF, for PCD's binary_compressed data (cmake/lidarqLzf.cmake).
include("${PROJECT_SOURCE_DIR}/cmake/lidarqLzf.cmake")
if(NOT TARGET lidarq::lzf)
  message(FATAL_ERROR "liblzf not found (Debian: liblzf-dev)")
endif()
target_link_libraries(lidarq PRIVATE lidarq::lzf)

# The ROS recordings (src/io/ros): bz2 and lz4 chunks of ROS 1 bags, zstd and lz4 chunks of
# MCAP and its CRC-32 (zlib), rosbag2's SQLite storage. Debian: libbz2-dev liblz4-dev
# libzstd-dev zlib1g-dev libsqlite3-dev.
find_package(BZip2 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIDARQ_LZ4 REQUIRED IMPORTED_TARGET GLOBAL liblz4)
pkg_check_modules(LIDARQ_ZSTD REQUIRED IMPORTED_TARGET GLOBAL libzstd)
target_link_libraries(lidarq PRIVATE BZip2::BZip2 ZLIB::ZLIB SQLite::SQLite3
                                     PkgConfig::LIDARQ_LZ4 PkgConfig::LIDARQ_ZSTD)
# libpcap, for the packet captures of src/io/pcap (Debian: libpcap0.8-dev): pcap and pcapng.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIDARQ_PCAP REQUIRED IMPORTED_TARGET libpcap)
target_link_libraries(lidarq PRIVATE PkgConfig::LIDARQ_PCAP)
