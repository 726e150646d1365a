# The Python module `nlgeo` (pybind11 + NumPy): meshes, exact signed distances, the sdf and solve
# jobs. Built when Debian's pybind11 and the Python/NumPy development files are found; otherwise
# one status line says what to install and the rest of the build goes on without it.
#
#   import nlgeo                      # PYTHONPATH=<build>/apps/python, or installed by cmake --install
#   s, n, p, t = nlgeo.signed_distance(nlgeo.load_mesh("part.stl"), points)

# Debian's interpreter (the one python3-pybind11, python3-numpy and python3-pytest belong to),
# unless the user chose one.
if(NOT DEFINED Python3_EXECUTABLE AND NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the nlgeo module")
elseif(DEFINED PYTHON_EXECUTABLE AND NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE ${PYTHON_EXECUTABLE} CACHE FILEPATH "Python interpreter of the nlgeo module")
endif()
set(nlgeo_python_packages "python3-dev python3-numpy python3-pybind11 pybind11-dev (and python3-pytest for the tests)")

if(NLGEO_SANITIZE)
  message(STATUS "nlgeo Python module: not built with NLGEO_SANITIZE (an instrumented module cannot load into Python)")
  return()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
if(NOT Python3_Development.Module_FOUND OR NOT Python3_NumPy_FOUND)
  message(STATUS "nlgeo Python module: not built (Python or NumPy development files not found); install ${nlgeo_python_packages}")
  return()
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "nlgeo Python module: not built (pybind11 not found); install ${nlgeo_python_packages}")
  return()
endif()
message(STATUS "nlgeo Python module: ${Python3_EXECUTABLE} (Python ${Python3_VERSION}, pybind11 ${pybind11_VERSION})")

# NO_EXTRAS: no link-time optimisation or stripping (the libraries it calls do the work).
pybind11_add_module(nlgeo_python MODULE NO_EXTRAS nlgeo_module.cpp)
set_target_properties(nlgeo_python PROPERTIES OUTPUT_NAME nlgeo LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
nlgeo_cxx(nlgeo_python)
target_link_libraries(nlgeo_python PRIVATE nlgeo_app nlgeo_geometry nlgeo_nonlocal nlgeo_warnings nlohmann_json::nlohmann_json
                                           tomlplusplus::tomlplusplus TBB::tbb)

# Installed next to other Python packages, finding the installed nlgeo libraries by RPATH.
set(NLGEO_PYTHON_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages
    CACHE STRING "Where cmake --install puts the nlgeo Python module (relative to the prefix, or absolute)")
if(IS_ABSOLUTE "${NLGEO_PYTHON_INSTALL_DIR}")
  set(nlgeo_python_full_dir "${NLGEO_PYTHON_INSTALL_DIR}")
else()
  set(nlgeo_python_full_dir "${CMAKE_INSTALL_PREFIX}/${NLGEO_PYTHON_INSTALL_DIR}")
endif()
file(RELATIVE_PATH nlgeo_python_to_lib "${nlgeo_python_full_dir}" "${CMAKE_INSTALL_FULL_LIBDIR}")
set_target_properties(nlgeo_python PROPERTIES INSTALL_RPATH "$ORIGIN/${nlgeo_python_to_lib}")
install(TARGETS nlgeo_python LIBRARY DESTINATION ${NLGEO_PYTHON_INSTALL_DIR})

if(NOT NLGEO_BUILD_TESTS)
  return()
endif()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import pytest" RESULT_VARIABLE nlgeo_no_pytest OUTPUT_QUIET ERROR_QUIET)
if(nlgeo_no_pytest)
  message(STATUS "nlgeo Python tests: not registered (pytest not found for ${Python3_EXECUTABLE}); install python3-pytest")
  return()
endif()
# One CTest test per pytest file; each finds the module in the build tree, the CLI and the data.
set(nlgeo_python_env
    PYTHONPATH=$<TARGET_FILE_DIR:nlgeo_python> MPLBACKEND=Agg PYTHONDONTWRITEBYTECODE=1 NLGEO_BINARY=$<TARGET_FILE:nlgeo>
    NLGEO_SOURCE_DIR=${PROJECT_SOURCE_DIR} NLGEO_BUILD_DIR=${PROJECT_BINARY_DIR} NLGEO_PYTHON_INSTALL_DIR=${NLGEO_PYTHON_INSTALL_DIR}
    CMAKE_COMMAND=${CMAKE_COMMAND})
foreach(name mesh distance sdf solve errors example install)
  add_test(NAME python_${name} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python/test_${name}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_${name} PROPERTIES ENVIRONMENT "${nlgeo_python_env}" LABELS "python;e2e" TIMEOUT 120)
endforeach()
# python_install and package_consumer both run cmake --install on this build: never at once.
set_tests_properties(python_install PROPERTIES RESOURCE_LOCK cmake_install)
