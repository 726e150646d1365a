# Tutorials, each a complete program against the installed API (<nlgeo/...> headers, the
# nlgeo::geometry and nlgeo::nonlocal targets), each run by a test:
#   ex1_distance      load a mesh, query exact signed distances on a grid, write a .vti
#   ex2_heat          a problem set up in code (regions, flux, Robin), solved, heat per region
#   distance_slice.py the Python module: distances of random points and a PNG of a slice
foreach(name ex1_distance ex2_heat)
  add_executable(${name} ${name}.cpp)
  nlgeo_cxx(${name})
  target_link_libraries(${name} PRIVATE nlgeo::geometry nlgeo::nonlocal nlgeo_warnings)
endforeach()
target_compile_definitions(ex1_distance PRIVATE NLGEO_EXAMPLE_DATA="${PROJECT_SOURCE_DIR}/data")

if(NLGEO_BUILD_TESTS)
  # The distance of the bundled sphere with a hole at h = 0.1, read back by VTK's own reader.
  add_test(NAME example_ex1_distance
           COMMAND sh -c "$<TARGET_FILE:ex1_distance> ${PROJECT_SOURCE_DIR}/data/meshes/sphereWithHole.stl 0.1 ex1.vti && /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/read_vtk.py ex1.vti sdf >/dev/null"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # Exits non-zero unless heat in = heat out and u = u* (its own check).
  add_test(NAME example_ex2_heat COMMAND ex2_heat 0.05)
  set_tests_properties(example_ex1_distance example_ex2_heat PROPERTIES LABELS "example;e2e" TIMEOUT 120)
endif()
