# GoogleTest suites, one executable per area. Each TEST is its own CTest test (gtest_discover_tests,
# listed when ctest runs), so `ctest -R Suite.Name` selects one property and `ctest -j` spreads a
# long suite over the cores.
include(GoogleTest)
find_package(Python3 COMPONENTS Interpreter)

function(nlgeo_test name)
  add_executable(${name} ${ARGN})
  nlgeo_cxx(${name})
  target_link_libraries(${name} PRIVATE nlgeo_geometry nlgeo_nonlocal nlgeo_warnings GTest::gtest GTest::gtest_main
                                        nlohmann_json::nlohmann_json TBB::tbb)
  target_compile_definitions(${name} PRIVATE NLGEO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             NLGEO_BINARY="$<TARGET_FILE:nlgeo>")
  gtest_discover_tests(${name} EXTRA_ARGS --gtest_brief=1 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                       DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name})
endfunction()

nlgeo_test(test_geometry_basics test_geometry_basics.cpp)
nlgeo_test(test_analytic_shapes test_analytic_shapes.cpp)
nlgeo_test(test_winding_number test_winding_number.cpp)
nlgeo_test(test_curvature test_curvature.cpp)
nlgeo_test(test_vtk_writer test_vtk_writer.cpp)
nlgeo_test(test_mesh_io test_mesh_io.cpp)
nlgeo_test(test_mesh_check test_mesh_check.cpp)
nlgeo_test(test_mesh_orientation test_mesh_orientation.cpp)
nlgeo_test(test_distance test_distance.cpp)
nlgeo_test(test_smooth_surface test_smooth_surface.cpp)
nlgeo_test(test_band_outputs test_band_outputs.cpp)
nlgeo_test(test_cli test_cli.cpp)
nlgeo_test(test_kernels test_kernels.cpp)
nlgeo_test(test_stencil test_stencil.cpp)
nlgeo_test(test_stencil_operator test_stencil_operator.cpp)
add_dependencies(test_cli nlgeo)
target_link_libraries(test_cli PRIVATE nlgeo_app)
add_dependencies(test_band_outputs nlgeo)
nlgeo_test(test_solver test_solver.cpp)
nlgeo_test(test_multigrid test_multigrid.cpp)
nlgeo_test(test_distributed_build test_distributed_build.cpp)
if(NLGEO_WITH_PETSC)  # BoomerAMG through PETSc; as root, Open MPI's singleton start needs no mpirun
  nlgeo_test(test_amg test_amg.cpp)
  if(TARGET nlgeo_petsc)
    add_dependencies(test_amg nlgeo_petsc)
  endif()
endif()
# MPI runs: the same scene on 1, 2 and 3 ranks through mpirun (Open MPI from Debian).
find_program(NLGEO_MPIRUN NAMES mpirun mpiexec)
if(NLGEO_WITH_PETSC AND NLGEO_MPIRUN)
  nlgeo_test(test_mpi test_mpi.cpp)
  target_compile_definitions(test_mpi PRIVATE NLGEO_MPIRUN="${NLGEO_MPIRUN}")
  add_dependencies(test_mpi nlgeo)
endif()
nlgeo_test(test_progress test_progress.cpp)
nlgeo_test(test_system_stages test_system_stages.cpp)
nlgeo_test(test_bench test_bench.cpp)
nlgeo_test(test_verification test_verification.cpp)
nlgeo_test(test_expression test_expression.cpp)
target_link_libraries(test_expression PRIVATE nlgeo_app)
nlgeo_test(test_scene test_scene.cpp)
target_link_libraries(test_scene PRIVATE nlgeo_app)
nlgeo_test(test_band_field test_band_field.cpp)
nlgeo_test(test_solve test_solve.cpp)
target_link_libraries(test_solve PRIVATE nlgeo_app)
add_dependencies(test_solve nlgeo)
nlgeo_test(test_bad_input test_bad_input.cpp)
target_link_libraries(test_bad_input PRIVATE tomlplusplus::tomlplusplus)
add_dependencies(test_bad_input nlgeo)
nlgeo_test(test_edges test_edges.cpp)
nlgeo_test(test_pinned_reports test_pinned_reports.cpp)
target_link_libraries(test_pinned_reports PRIVATE nlgeo_app)

# The installed CMake package, used by a project of its own (tests/consumer). Not under the
# sanitizers: the consumer is built without them and could not load instrumented libraries.
if(NOT NLGEO_SANITIZE)
  add_test(NAME package_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer
                   -DCXX=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(package_consumer PROPERTIES LABELS package TIMEOUT 300 RESOURCE_LOCK cmake_install)
endif()
