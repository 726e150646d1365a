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
target_link_libraries(nlgeo PRIVATE nlgeo_geometry nlgeo_nonlocal nlgeo_warnings CLI11::CLI11
                                    nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(nlgeo PRIVATE NLGEO_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
