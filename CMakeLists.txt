cmake_minimum_required(VERSION 3.20)
project(nlgeo VERSION 0.1.0 LANGUAGES CXX)

# Top-level-only switches; nothing here leaks into consumers as global flags.
option(NLGEO_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(NLGEO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NLGEO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(NLGEO_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; bash scripts/setup.sh fuzz)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Debian's OpenVDB ships only a find module.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)

find_package(TBB REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(OpenVDB REQUIRED)
find_package(assimp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(muparser CONFIG REQUIRED)
find_package(tomlplusplus CONFIG REQUIRED)

include(cmake/warnings.cmake)

add_subdirectory(geometry)
add_subdirectory(nonlocal)
add_subdirectory(apps)

if(NLGEO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# With tests: the fuzz targets as corpus-replay tests; with NLGEO_FUZZ: as libFuzzer executables.
if(NLGEO_BUILD_TESTS OR NLGEO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
