# ctest's package_consumer: cmake -DBUILD=<nlgeo build> -DWORK=<scratch> -DCXX=<compiler> -P run.cmake
# Installs the build into WORK/prefix, then configures, builds and runs tests/consumer against it,
# as another project would (find_package(nlgeo), nlgeo::geometry, nlgeo::nonlocal), and compiles
# each installed header alone.
foreach(var BUILD WORK CXX)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run.cmake needs -D${var}=...")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " line "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${line}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
# Only the public headers: internal ones (detail/, the PETSc module) stay in the source tree.
file(GLOB_RECURSE internal ${WORK}/prefix/include/nlgeo/*/detail/* ${WORK}/prefix/include/nlgeo/*/petsc/*)
if(internal)
  message(FATAL_ERROR "internal headers installed: ${internal}")
endif()
run(${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK}/build -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${WORK}/prefix -DNLGEO_PREFIX=${WORK}/prefix)
run(${CMAKE_COMMAND} --build ${WORK}/build -j 2)
run(${WORK}/build/consumer)
# The installed command runs from the prefix too (its RPATH finds the installed libraries), and
# finds the bundled data and scripts beside itself, not in the checkout it was built from.
execute_process(COMMAND ${WORK}/prefix/bin/nlgeo --version RESULT_VARIABLE rc OUTPUT_VARIABLE version)
file(REAL_PATH ${WORK}/prefix/share/nlgeo share)
if(NOT rc EQUAL 0 OR NOT version MATCHES "data: ${share}/data\nscripts: ${share}/scripts")
  message(FATAL_ERROR "the installed nlgeo does not find its data in ${share} (rc ${rc}):\n${version}")
endif()
if(NOT EXISTS ${share}/data/scenes/spot_cooling.toml OR NOT EXISTS ${share}/scripts/peer_fem.py)
  message(FATAL_ERROR "data or scripts not installed in ${share}")
endif()
