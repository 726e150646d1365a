# The command's pieces that tests and the Python module use directly (expressions, scenes, the
# planner, the sdf and solve jobs); the nlgeo executable links them.
add_library(nlgeo_app STATIC
  expression.cpp
  scene.cpp
  planner.cpp
  progress.cpp
  solve_job.cpp
  output_staging.cpp
  scene_data.cpp
  grid_fields.cpp
  json_report.cpp
  geometry_warnings.cpp
  domain_checks.cpp
  sdf_job.cpp
)
nlgeo_cxx(nlgeo_app)
# Position-independent so that the Python module (a shared object) can link it.
set_target_properties(nlgeo_app PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(nlgeo_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_app PUBLIC nlgeo_geometry nlgeo_nonlocal nlohmann_json::nlohmann_json
                                PRIVATE nlgeo_warnings muparser::muparser tomlplusplus::tomlplusplus TBB::tbb)

add_executable(nlgeo
  main.cpp
  cmd_check.cpp
  cmd_sdf.cpp
  cmd_bench.cpp
  bench_solve.cpp
  bench_accuracy.cpp
  bench_stress.cpp
  cmd_verify.cpp
  cmd_solve.cpp
)
target_link_libraries(nlgeo PRIVATE nlgeo_app nlgeo_geometry nlgeo_nonlocal nlgeo_warnings CLI11::CLI11
                                    nlohmann_json::nlohmann_json TBB::tbb)
nlgeo_cxx(nlgeo)
if(TARGET nlgeo_petsc)  # loaded at run time by problem.preconditioner = "amg"
  add_dependencies(nlgeo nlgeo_petsc)
endif()
target_compile_definitions(nlgeo PRIVATE NLGEO_DATA_DIR="${PROJECT_SOURCE_DIR}/data" NLGEO_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
