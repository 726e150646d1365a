# A project outside nlgeo that uses its installed CMake package: tests/consumer/run.cmake installs
# nlgeo into a scratch prefix, configures this against it, builds and runs it.
cmake_minimum_required(VERSION 3.21)
project(nlgeo_consumer LANGUAGES CXX)
find_package(nlgeo 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE nlgeo::geometry nlgeo::nonlocal)

# Every installed header compiles on its own, with only the prefix's include/ and Eigen on the
# include path: one translation unit per header, which includes nothing else.
find_package(Eigen3 REQUIRED NO_MODULE)
file(GLOB_RECURSE headers RELATIVE ${NLGEO_PREFIX}/include ${NLGEO_PREFIX}/include/nlgeo/*)
list(LENGTH headers count)
if(count LESS 20)
  message(FATAL_ERROR "only ${count} headers installed in ${NLGEO_PREFIX}/include/nlgeo")
endif()
set(units)
foreach(header ${headers})
  string(MAKE_C_IDENTIFIER ${header} name)
  set(unit ${CMAKE_CURRENT_BINARY_DIR}/alone/${name}.cpp)
  file(WRITE ${unit} "#include <${header}>\n")
  list(APPEND units ${unit})
endforeach()
add_library(headers_alone OBJECT ${units})
target_compile_features(headers_alone PRIVATE cxx_std_20)
target_include_directories(headers_alone PRIVATE ${NLGEO_PREFIX}/include)
target_link_libraries(headers_alone PRIVATE Eigen3::Eigen)
target_compile_options(headers_alone PRIVATE -Wall -Werror)
message(STATUS "compiling ${count} installed headers alone")
