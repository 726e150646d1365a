cmake_minimum_required(VERSION 3.21)
project(nlgeo VERSION 0.1.0 LANGUAGES CXX)

include(GNUInstallDirs)

# Switches. Warnings, -Werror, sanitizers and the default build type apply only when nlgeo is the
# top-level project: a parent project that adds it with add_subdirectory keeps its own flags.
option(NLGEO_BUILD_APPS "Build the nlgeo command (needs CLI11, toml++, muparser, nlohmann_json)" ON)
option(NLGEO_BUILD_TESTS "Build the GoogleTest suites (needs the apps)" ${PROJECT_IS_TOP_LEVEL})
option(NLGEO_BUILD_EXAMPLES "Build the tutorials of examples/ (run by the tests)" ${PROJECT_IS_TOP_LEVEL})
option(NLGEO_BUILD_PYTHON "Build the Python module when pybind11 and NumPy are found" ON)
option(NLGEO_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(NLGEO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NLGEO_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; bash scripts/setup.sh fuzz)" OFF)
option(NLGEO_SHARED_LIBS "Build nlgeo's libraries as shared libraries" ON)
# hypre BoomerAMG through PETSc as a third preconditioner (nonlocal/amg_preconditioner): on by
# default when pkg-config finds PETSc (Debian: libpetsc-real-dev), off otherwise.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(PETSC QUIET IMPORTED_TARGET PETSc)
  # Debian's PETSc.pc does not name MPI's headers, which petscsys.h includes.
  pkg_check_modules(PETSC_MPI QUIET IMPORTED_TARGET mpi-c)
endif()
if(PETSC_FOUND AND PETSC_MPI_FOUND)
  set(nlgeo_petsc_default ON)
else()
  set(nlgeo_petsc_default OFF)
endif()
option(NLGEO_WITH_PETSC "Build the BoomerAMG preconditioner (needs PETSc with hypre, found by pkg-config)" ${nlgeo_petsc_default})
if(NLGEO_WITH_PETSC AND NOT (PETSC_FOUND AND PETSC_MPI_FOUND))
  message(FATAL_ERROR "NLGEO_WITH_PETSC is ON but pkg-config finds no PETSc (PETSc.pc) or MPI (mpi-c.pc): "
                      "apt-get install libpetsc-real-dev, or configure with -DNLGEO_WITH_PETSC=OFF")
endif()
# Our own scope only: a parent project's BUILD_SHARED_LIBS (cache or not) is left as it was.
set(BUILD_SHARED_LIBS ${NLGEO_SHARED_LIBS})
# Debian's OpenVDB ships only a find module, FindOpenVDB.cmake, in this folder.
set(NLGEO_OPENVDB_MODULE_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB"
    CACHE PATH "Folder holding FindOpenVDB.cmake")

if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
  # Installed programs find the installed libraries next to them.
  file(RELATIVE_PATH nlgeo_bin_to_lib "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_LIBDIR}")
  set(CMAKE_INSTALL_RPATH "$ORIGIN/${nlgeo_bin_to_lib}")
endif()

list(APPEND CMAKE_MODULE_PATH ${NLGEO_OPENVDB_MODULE_DIR})
find_package(TBB REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
# FindOpenVDB sets BUILD_SHARED_LIBS ON in our scope (docs/design.md section 9): keep ours.
set(nlgeo_shared_libs ${BUILD_SHARED_LIBS})
find_package(OpenVDB REQUIRED)
set(BUILD_SHARED_LIBS ${nlgeo_shared_libs})
find_package(assimp REQUIRED)
if(NLGEO_BUILD_APPS OR NLGEO_BUILD_TESTS OR NLGEO_FUZZ)
  find_package(CLI11 REQUIRED)
  find_package(nlohmann_json REQUIRED)
  find_package(muparser CONFIG REQUIRED)
  find_package(tomlplusplus CONFIG REQUIRED)
endif()

include(cmake/warnings.cmake)
if(NLGEO_BUILD_TESTS)
  enable_testing()  # before apps/python, which registers its pytest files
endif()

add_subdirectory(geometry)
add_subdirectory(nonlocal)
if(NLGEO_BUILD_APPS OR NLGEO_BUILD_TESTS)
  add_subdirectory(apps)
endif()
if(NLGEO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(NLGEO_BUILD_PYTHON AND (NLGEO_BUILD_APPS OR NLGEO_BUILD_TESTS))
  add_subdirectory(apps/python)
endif()

include(cmake/package.cmake)
include(cmake/docs.cmake)

if(NLGEO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
# With tests: the fuzz targets as corpus-replay tests; with NLGEO_FUZZ: as libFuzzer executables.
if(NLGEO_BUILD_TESTS OR NLGEO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
