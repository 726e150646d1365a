# The command's pieces that tests use directly (expressions, scenes, the planner, the solve job);
# the nlgeo executable links them.
add_library(nlgeo_app STATIC
  expression.cpp
  scene.cpp
  planner.cpp
  progress.cpp
  solve_job.cpp
  json_report.cpp
  geometry_warnings.cpp
  domain_checks.cpp
)
target_include_directories(nlgeo_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_app PUBLIC nlgeo_geometry nlgeo_nonlocal nlgeo_warnings nlohmann_json::nlohmann_json PRIVATE muparser::muparser tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json TBB::tbb)

add_executable(nlgeo
  main.cpp
  cmd_check.cpp
  cmd_sdf.cpp
  cmd_bench.cpp
  bench_solve.cpp
  cmd_verify.cpp
  sdf_job.cpp
  cmd_solve.cpp
)
target_link_libraries(nlgeo PRIVATE nlgeo_app nlgeo_geometry nlgeo_nonlocal nlgeo_warnings CLI11::CLI11
                                    nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(nlgeo PRIVATE NLGEO_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
