# GoogleTest suites, one executable per area, each registered with CTest as one test so that
# expensive fixtures (bands of real meshes) are built once per suite.
find_package(Python3 COMPONENTS Interpreter)

function(nlgeo_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE nlgeo_geometry nlgeo_nonlocal nlgeo_warnings GTest::gtest GTest::gtest_main
                                        nlohmann_json::nlohmann_json TBB::tbb)
  target_compile_definitions(${name} PRIVATE NLGEO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             NLGEO_BINARY="$<TARGET_FILE:nlgeo>")
  add_test(NAME ${name} COMMAND ${name} --gtest_brief=1)
  set_tests_properties(${name} PROPERTIES WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endfunction()

nlgeo_test(test_geometry_basics test_geometry_basics.cpp)
nlgeo_test(test_analytic_shapes test_analytic_shapes.cpp)
nlgeo_test(test_winding_number test_winding_number.cpp)
nlgeo_test(test_curvature test_curvature.cpp)
nlgeo_test(test_vtk_writer test_vtk_writer.cpp)
nlgeo_test(test_mesh_io test_mesh_io.cpp)
nlgeo_test(test_mesh_check test_mesh_check.cpp)
nlgeo_test(test_distance test_distance.cpp)
nlgeo_test(test_band_outputs test_band_outputs.cpp)
nlgeo_test(test_cli test_cli.cpp)
nlgeo_test(test_kernels test_kernels.cpp)
nlgeo_test(test_stencil test_stencil.cpp)
nlgeo_test(test_stencil_operator test_stencil_operator.cpp)
add_dependencies(test_cli nlgeo)
add_dependencies(test_band_outputs nlgeo)
nlgeo_test(test_solver test_solver.cpp)
nlgeo_test(test_verification test_verification.cpp)
nlgeo_test(test_expression test_expression.cpp)
target_link_libraries(test_expression PRIVATE nlgeo_app)
