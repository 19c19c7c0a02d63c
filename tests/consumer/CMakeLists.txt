# A project outside lidarq that uses its installed package, as a user's would: the test suite
# builds it against a `cmake --install` of this build (tests/consumer/run.cmake) and runs it.
cmake_minimum_required(VERSION 3.25)
project(lidarq_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(lidarq 0.1 REQUIRED)

add_executable(lidarq_consumer main.cpp)
target_link_libraries(lidarq_consumer PRIVATE lidarq::lidarq)
