# The Python package `lidarq`: the compiled module lidarq._lidarq (pybind11, src/) and the
# pure-Python files of lidarq/, assembled in ${CMAKE_BINARY_DIR}/python/lidarq so that
# PYTHONPATH=<build>/python imports the package straight from the build tree (ctest does).
# Debian's /usr/bin/python3, whose numpy, dask and pytest packages tools/setup.sh installs, not
# whichever python3 comes first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(LIDARQ_PYTHON_DIR "${CMAKE_BINARY_DIR}/python" CACHE INTERNAL "")

# A shared object links these static libraries: they must be position-independent.
set_property(TARGET lidarq lidarq_setup_cli lidarq_cli_lib PROPERTY POSITION_INDEPENDENT_CODE ON)

file(GLOB LIDARQ_PY_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
# NO_EXTRAS: no LTO (it relinks the static libraries serially for minutes, for nothing measurable)
pybind11_add_module(lidarq_python MODULE NO_EXTRAS ${LIDARQ_PY_SOURCES})
set_target_properties(lidarq_python PROPERTIES
  OUTPUT_NAME _lidarq
  LIBRARY_OUTPUT_DIRECTORY "${LIDARQ_PYTHON_DIR}/lidarq")
# src/cpu/cpu_scorer.hpp: a cpu scorer with a given thread count (a fleet worker's share).
target_include_directories(lidarq_python PRIVATE "${PROJECT_SOURCE_DIR}/src")
target_link_libraries(lidarq_python PRIVATE lidarq lidarq_cli_lib nlohmann_json::nlohmann_json fmt::fmt)
lidarq_warnings(lidarq_python)

# The pure-Python files, copied beside the module (configure_file re-runs cmake when one
# changes, so an edit reaches the build tree with the next build).
file(GLOB LIDARQ_PY_FILES CONFIGURE_DEPENDS RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/lidarq"
     "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/*.py" "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/*.pyi"
     "${CMAKE_CURRENT_SOURCE_DIR}/lidarq/py.typed")
foreach(f IN LISTS LIDARQ_PY_FILES)
  configure_file("lidarq/${f}" "${LIDARQ_PYTHON_DIR}/lidarq/${f}" COPYONLY)
endforeach()

# `cmake --install`: the package into PREFIX/lib/python3/dist-packages (Debian's layout).
set(LIDARQ_INSTALL_PYTHONDIR "lib/python3/dist-packages" CACHE STRING
    "Where the Python package goes, under the prefix")
install(TARGETS lidarq_python LIBRARY DESTINATION "${LIDARQ_INSTALL_PYTHONDIR}/lidarq")
install(DIRECTORY "${LIDARQ_PYTHON_DIR}/lidarq/" DESTINATION "${LIDARQ_INSTALL_PYTHONDIR}/lidarq"
        FILES_MATCHING PATTERN "*.py" PATTERN "*.pyi" PATTERN "py.typed")

# pytest over tests/, one ctest test per file so ctest -j runs them side by side. They import
# the package from the build tree and run the `lidarq` just built.
if(LIDARQ_BUILD_TESTS)
  file(GLOB LIDARQ_PY_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py")
  foreach(t IN LISTS LIDARQ_PY_TESTS)
    get_filename_component(name "${t}" NAME_WE)
    add_test(NAME "Python.${name}"
      COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${t}")
    set_tests_properties("Python.${name}" PROPERTIES
      ENVIRONMENT "PYTHONPATH=${LIDARQ_PYTHON_DIR};LIDARQ_CLI=$<TARGET_FILE:lidarq_cli>;LIDARQ_DATA_DIR=${LIDARQ_DATA_DIR};VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json;MESA_SHADER_CACHE_DISABLE=true;LIDARQ_VALIDATION=1;PYTHONDONTWRITEBYTECODE=1"
      SKIP_RETURN_CODE 5)
  endforeach()
endif()
