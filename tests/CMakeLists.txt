# GoogleTest suites, one executable per area. Each TEST is its own CTest test (gtest_discover_tests,
# listed when ctest runs), so `ctest -R Suite.Name` selects one property and `ctest -j` spreads a
# long suite over the cores.
include(GoogleTest)
find_package(Python3 COMPONENTS Interpreter)

# nlgeo_test(NAME LABELS...): tests/NAME.cpp as one executable, each TEST its own CTest test with
# the labels given and the executable's name. The labels select a loop:
#   unit  the libraries and the app library in-process (ctest -L unit: under a minute on 2 cores)
#   e2e   suites that spawn the nlgeo binary (their files are named e2e_*.cpp)
#   mpi   runs through mpirun;  slow  suites of more than about 20 s
function(nlgeo_test name)
  add_executable(${name} ${name}.cpp)
  nlgeo_cxx(${name})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})  # "tests/...", "apps/common/..."
  target_link_libraries(${name} PRIVATE nlgeo_geometry nlgeo_nonlocal nlgeo_warnings GTest::gtest GTest::gtest_main
                                        nlohmann_json::nlohmann_json TBB::tbb)
  target_compile_definitions(${name} PRIVATE NLGEO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             NLGEO_BINARY="$<TARGET_FILE:nlgeo>")
  if(name MATCHES "^e2e_")
    add_dependencies(${name} nlgeo)
  endif()
  gtest_discover_tests(${name} EXTRA_ARGS --gtest_brief=1 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                       DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS)
  # gtest_discover_tests passes PROPERTIES on as a flat list, so a test could get only one label:
  # set them from a script of our own that ctest runs after the discovery's (same order).
  set(labels_script ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  file(WRITE ${labels_script} "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${name};${ARGN}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_script})
endfunction()

# The libraries, in-process.
foreach(name test_geometry_basics test_analytic_shapes test_winding_number test_curvature test_vtk_writer test_mesh_io
             test_mesh_check test_mesh_orientation test_distance test_smooth_surface test_kernels test_stencil
             test_stencil_operator test_solver test_multigrid test_distributed_build test_system_stages
             test_bench test_verification test_band_field test_edges)
  nlgeo_test(${name} unit)
endforeach()
# The app library, in-process.
foreach(name test_expression test_scene test_pinned_reports test_progress)
  nlgeo_test(${name} unit)
  target_link_libraries(${name} PRIVATE nlgeo_app)
endforeach()
if(NLGEO_WITH_PETSC)  # BoomerAMG through PETSc; as root, Open MPI's singleton start needs no mpirun
  nlgeo_test(test_amg unit)
  if(TARGET nlgeo_petsc)
    add_dependencies(test_amg nlgeo_petsc)
  endif()
endif()

# The nlgeo binary, spawned.
nlgeo_test(e2e_cli e2e)
target_link_libraries(e2e_cli PRIVATE nlgeo_app)
nlgeo_test(e2e_band_outputs e2e)
nlgeo_test(e2e_solve e2e slow)
target_link_libraries(e2e_solve PRIVATE nlgeo_app)
nlgeo_test(e2e_bad_input e2e)
target_link_libraries(e2e_bad_input PRIVATE tomlplusplus::tomlplusplus)
nlgeo_test(e2e_dirty_meshes e2e slow)
# MPI runs: the same scene on 1, 2 and 3 ranks through mpirun (Open MPI from Debian).
find_program(NLGEO_MPIRUN NAMES mpirun mpiexec)
if(NLGEO_WITH_PETSC AND NLGEO_MPIRUN)
  nlgeo_test(e2e_mpi e2e mpi slow)
  target_compile_definitions(e2e_mpi PRIVATE NLGEO_MPIRUN="${NLGEO_MPIRUN}")
endif()

# The installed CMake package, used by a project of its own (tests/consumer). Not under the
# sanitizers: the consumer is built without them and could not load instrumented libraries.
if(NOT NLGEO_SANITIZE)
  add_test(NAME package_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer
                   -DCXX=${CMAKE_CXX_COMPILER} -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(package_consumer PROPERTIES LABELS "package;slow" TIMEOUT 300 RESOURCE_LOCK cmake_install)
endif()
