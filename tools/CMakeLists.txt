# The frame setup's command-line options (tools/common/), shared by `lidarq` and the replay so
# both take the same options.
add_library(lidarq_setup_cli STATIC "${CMAKE_CURRENT_SOURCE_DIR}/common/setup_cli.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/common/verdict_cli.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/common/warning_log.cpp")
target_include_directories(lidarq_setup_cli PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/common")
target_link_libraries(lidarq_setup_cli PUBLIC lidarq CLI11::CLI11 PRIVATE fmt::fmt)
lidarq_warnings(lidarq_setup_cli)

# The `lidarq` command: tools/lidarq/main.cpp dispatches to one file per subcommand. Everything
# but main.cpp is a static library, so the Python module (python/) builds its records, reads
# scan's inputs and appends to scan's journal with the very same code: a field added to a record
# appears in Python without an edit there.
file(GLOB LIDARQ_CLI_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/*.cpp")
list(REMOVE_ITEM LIDARQ_CLI_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/main.cpp")
add_library(lidarq_cli_lib STATIC ${LIDARQ_CLI_SOURCES})
target_include_directories(lidarq_cli_lib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/lidarq")
target_compile_definitions(lidarq_cli_lib PRIVATE LIDARQ_DATA_DIR="${LIDARQ_DATA_DIR}")
target_link_libraries(lidarq_cli_lib PUBLIC lidarq lidarq_setup_cli CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
lidarq_warnings(lidarq_cli_lib)
add_executable(lidarq_cli "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/main.cpp")
set_target_properties(lidarq_cli PROPERTIES OUTPUT_NAME lidarq RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(lidarq_cli PRIVATE lidarq_cli_lib)
# replay-udp reads a capture's datagrams with the library's own reader (src/io/pcap).
target_include_directories(lidarq_cli_lib PRIVATE "${PROJECT_SOURCE_DIR}/src")
lidarq_warnings(lidarq_cli)

# `lidarq-monitor-replay`: a recorded drive through lidarq::Monitor at its real rate
# (tools/monitor_replay/). test_monitor runs it, so it is built before that test.
file(GLOB LIDARQ_MONITOR_REPLAY_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/monitor_replay/*.cpp")
add_executable(lidarq_monitor_replay ${LIDARQ_MONITOR_REPLAY_SOURCES})
set_target_properties(lidarq_monitor_replay PROPERTIES OUTPUT_NAME lidarq-monitor-replay RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(lidarq_monitor_replay PRIVATE lidarq lidarq_setup_cli CLI11::CLI11 fmt::fmt)
lidarq_warnings(lidarq_monitor_replay)
function(lidarq_monitor_replay_test_dependency)
  if(TARGET test_monitor)
    add_dependencies(test_monitor lidarq_monitor_replay)
  endif()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL lidarq_monitor_replay_test_dependency)

# `lidarq-bench-plot`: bench/RESULTS.md's tables and docs/images/bench_*.png from lidarq_bench
# JSON (tools/bench_plot/); tools/compare-devices calls it.
file(GLOB LIDARQ_BENCH_PLOT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_plot/*.cpp")
add_executable(lidarq_bench_plot ${LIDARQ_BENCH_PLOT_SOURCES})
set_target_properties(lidarq_bench_plot PROPERTIES OUTPUT_NAME lidarq-bench-plot RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(lidarq_bench_plot PRIVATE lidarq CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
lidarq_warnings(lidarq_bench_plot)

# `lidarq-evaluate`: regenerates docs/EVALUATION.md and docs/images/eval_*.png (tools/evaluate/).
file(GLOB LIDARQ_EVALUATE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/evaluate/*.cpp")
add_executable(lidarq_evaluate ${LIDARQ_EVALUATE_SOURCES})
set_target_properties(lidarq_evaluate PROPERTIES OUTPUT_NAME lidarq-evaluate RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
target_link_libraries(lidarq_evaluate PRIVATE lidarq CLI11::CLI11 fmt::fmt)
lidarq_warnings(lidarq_evaluate)
