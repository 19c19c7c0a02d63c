cmake_minimum_required(VERSION 3.25)
project(lidarq VERSION 0.1.0 LANGUAGES CXX)

# The LiDAR pointcloud anomaly metric (spatial autocorrelation of ranges, weighted by intensity)
# as a library, a command-line tool, tests and benchmarks. Every dependency is a Debian package;
# tools/setup.sh installs them.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LIDARQ_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LIDARQ_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(LIDARQ_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LIDARQ_FUZZ "Build the libFuzzer targets in fuzz/ (clang; tools/fuzz.sh)" OFF)
# Off in sanitizer builds: an instrumented module cannot load into an uninstrumented python3.
if(LIDARQ_SANITIZE)
  set(lidarq_python_default OFF)
else()
  set(lidarq_python_default ON)
endif()
option(LIDARQ_BUILD_PYTHON "Build the Python module (python/; pybind11, /usr/bin/python3)"
       ${lidarq_python_default})
include(GNUInstallDirs)
include(cmake/Warnings.cmake)

if(LIDARQ_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

set(CMAKE_THREAD_PREFER_PTHREAD ON)
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
find_program(SPIRV_DIS spirv-dis)

include(cmake/Shaders.cmake)

# The directory that ../shared/data lives in, baked into tests, benchmarks and the demo as a
# default; LIDARQ_DATA_DIR in the environment overrides it at run time.
set(LIDARQ_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real LiDAR frames")

add_subdirectory(shaders)
add_subdirectory(src)
add_subdirectory(tools)
include(cmake/Install.cmake)
if(LIDARQ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LIDARQ_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(LIDARQ_FUZZ)
  add_subdirectory(fuzz)
endif()
if(LIDARQ_BUILD_PYTHON)
  add_subdirectory(python)
endif()
