# The `lidarq` command: tools/lidarq/main.cpp dispatches to one file per subcommand.
file(GLOB LIDARQ_CLI_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/*.cpp")
add_executable(lidarq_cli ${LIDARQ_CLI_SOURCES})
set_target_properties(lidarq_cli PROPERTIES OUTPUT_NAME lidarq RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_include_directories(lidarq_cli PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/lidarq")
target_compile_definitions(lidarq_cli PRIVATE LIDARQ_DATA_DIR="${LIDARQ_DATA_DIR}")
target_link_libraries(lidarq_cli PRIVATE lidarq CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_compile_options(lidarq_cli PRIVATE -Wall -Wextra)
