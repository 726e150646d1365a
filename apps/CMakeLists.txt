# Pieces of the command that tests use directly (scene expressions); the nlgeo executable links them.
add_library(nlgeo_app STATIC
  expression.cpp
)
target_include_directories(nlgeo_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_app PUBLIC nlgeo_geometry nlgeo_warnings PRIVATE muparser::muparser TBB::tbb)

add_executable(nlgeo
  main.cpp
  cmd_check.cpp
  cmd_sdf.cpp
  cmd_bench.cpp
  bench_solve.cpp
  cmd_verify.cpp
  json_report.cpp
  sdf_job.cpp
)
target_link_libraries(nlgeo PRIVATE nlgeo_app nlgeo_geometry nlgeo_nonlocal nlgeo_warnings CLI11::CLI11
                                    nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(nlgeo PRIVATE NLGEO_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
