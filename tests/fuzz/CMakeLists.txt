# Fuzz targets (tests/fuzz/README.md): fuzz_mesh, fuzz_scene, fuzz_expression, one .cpp each.
#
# NLGEO_FUZZ=ON (clang only): libFuzzer executables under ASan + UBSan. They compile the few
# project sources they reach themselves, with the fuzz flags, instead of linking nlgeo_geometry
# (OpenVDB, the distance band, ...), so the clang build stays small.
# Otherwise (the normal build with tests): the same targets as plain executables with a replay
# driver (replay_main.cpp), linked to the project libraries, and ctest tests that replay the seed
# corpus and the regressions; in the sanitize build they run under ASan + UBSan too.
set(fuzz_targets mesh scene expression)

if(NLGEO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NLGEO_FUZZ needs clang's libFuzzer: configure with CC=clang-14 CXX=clang++-14 "
                        "(bash scripts/setup.sh fuzz)")
  endif()
  set(fuzz_compile -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                   -fno-omit-frame-pointer -gline-tables-only)
  set(fuzz_link -fsanitize=fuzzer,address,undefined)

  # Mesh loading and checking, and what they call.
  add_library(nlgeo_fuzz_geometry STATIC
    ${PROJECT_SOURCE_DIR}/geometry/atomic_file.cpp
    ${PROJECT_SOURCE_DIR}/geometry/degenerate_faces.cpp
    ${PROJECT_SOURCE_DIR}/geometry/hole_filling.cpp
    ${PROJECT_SOURCE_DIR}/geometry/input_file.cpp
    ${PROJECT_SOURCE_DIR}/geometry/mesh_check.cpp
    ${PROJECT_SOURCE_DIR}/geometry/mesh_file_check.cpp
    ${PROJECT_SOURCE_DIR}/geometry/mesh_io.cpp
    ${PROJECT_SOURCE_DIR}/geometry/mesh_orientation.cpp
    ${PROJECT_SOURCE_DIR}/geometry/triangle_mesh.cpp
    ${PROJECT_SOURCE_DIR}/geometry/winding_number.cpp)
  target_include_directories(nlgeo_fuzz_geometry PUBLIC ${NLGEO_BUILD_INCLUDE_DIR})
  nlgeo_cxx(nlgeo_fuzz_geometry)
  target_compile_options(nlgeo_fuzz_geometry PUBLIC ${fuzz_compile})
  target_link_libraries(nlgeo_fuzz_geometry PUBLIC CGAL::CGAL assimp::assimp TBB::tbb Eigen3::Eigen)

  # Scenes and expressions. toml++ is compiled header-only here (its .inl files ship in
  # libtomlplusplus-dev) so that its parser, which sees every scene byte first, is instrumented
  # too; the normal build links Debian's libtomlplusplus.so. Its assertions are off, as in that
  # library (toml_config.hpp).
  add_library(nlgeo_fuzz_app STATIC ${PROJECT_SOURCE_DIR}/apps/common/scene.cpp ${PROJECT_SOURCE_DIR}/apps/common/expression.cpp
                                    ${PROJECT_SOURCE_DIR}/geometry/input_file.cpp)
  target_include_directories(nlgeo_fuzz_app PUBLIC ${PROJECT_SOURCE_DIR} ${NLGEO_BUILD_INCLUDE_DIR})
  nlgeo_cxx(nlgeo_fuzz_app)
  target_compile_options(nlgeo_fuzz_app PUBLIC ${fuzz_compile})
  target_compile_definitions(nlgeo_fuzz_app PRIVATE TOML_HEADER_ONLY=1)
  target_compile_options(nlgeo_fuzz_app PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/toml_config.hpp)
  target_link_libraries(nlgeo_fuzz_app PUBLIC muparser::muparser nlohmann_json::nlohmann_json TBB::tbb Eigen3::Eigen)

  foreach(name ${fuzz_targets})
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    nlgeo_cxx(fuzz_${name})
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})  # "tests/fuzz/..."
    target_link_options(fuzz_${name} PRIVATE ${fuzz_link})
  endforeach()
  target_link_libraries(fuzz_mesh PRIVATE nlgeo_fuzz_geometry)
  target_link_libraries(fuzz_scene PRIVATE nlgeo_fuzz_app)
  target_link_libraries(fuzz_expression PRIVATE nlgeo_fuzz_app)
  add_custom_target(fuzz_targets DEPENDS fuzz_mesh fuzz_scene fuzz_expression)
elseif(NLGEO_BUILD_TESTS)
  foreach(name ${fuzz_targets})
    add_executable(fuzz_${name} fuzz_${name}.cpp replay_main.cpp)
    nlgeo_cxx(fuzz_${name})
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})  # "tests/fuzz/..."
    target_link_libraries(fuzz_${name} PRIVATE nlgeo_warnings)
    add_test(NAME fuzz_${name}_replay
             COMMAND fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    # A regression that hangs fails in minutes, not at ctest's default of 25.
    set_tests_properties(fuzz_${name}_replay PROPERTIES TIMEOUT 120 LABELS "fuzz;unit")
  endforeach()
  target_link_libraries(fuzz_mesh PRIVATE nlgeo_geometry)
  target_link_libraries(fuzz_scene PRIVATE nlgeo_app)
  target_link_libraries(fuzz_expression PRIVATE nlgeo_app)
endif()
