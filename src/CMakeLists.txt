# The lidarq library: core (projection, metric, reference scorer), io (one reader per format)
# and vulkan (RAII handles, device selection, the Vulkan scorer). Files are picked up by folder,
# so adding a source file needs no edit here.
file(GLOB_RECURSE LIDARQ_SOURCES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/vulkan/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/cpu/*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/sim/*.cpp")
add_library(lidarq STATIC ${LIDARQ_SOURCES})
target_include_directories(lidarq
  PUBLIC "${CMAKE_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(lidarq
  PUBLIC Threads::Threads
  PRIVATE Vulkan::Vulkan Eigen3::Eigen fmt::fmt lidarq_shaders)
target_compile_options(lidarq PRIVATE -Wall -Wextra -Wpedantic)
