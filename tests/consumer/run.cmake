# ctest's package_consumer: cmake -DBUILD=<nlgeo build> -DWORK=<scratch> -DCXX=<compiler> -P run.cmake
# Installs the build into WORK/prefix, then configures, builds and runs tests/consumer against it,
# as another project would (find_package(nlgeo), nlgeo::geometry, nlgeo::nonlocal).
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
run(${CMAKE_COMMAND} -S ${CMAKE_CURRENT_LIST_DIR} -B ${WORK}/build -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${WORK}/prefix)
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/consumer)
# The installed command runs from the prefix too (its RPATH finds the installed libraries).
run(${WORK}/prefix/bin/nlgeo --version)
