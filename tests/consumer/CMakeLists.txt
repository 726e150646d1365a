# A project outside nlgeo that uses its installed CMake package: tests/consumer/run.cmake installs
# nlgeo into a scratch prefix, configures this against it, builds and runs it.
cmake_minimum_required(VERSION 3.21)
project(nlgeo_consumer LANGUAGES CXX)
find_package(nlgeo 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE nlgeo::geometry nlgeo::nonlocal)
