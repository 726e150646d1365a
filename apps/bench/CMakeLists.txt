# The benchmarks behind `nlgeo bench solve|accuracy|stress` (`bench sdf` lives with the command).
add_library(nlgeo_bench STATIC
  bench_solve.cpp
  bench_accuracy.cpp
  bench_stress.cpp
)
nlgeo_cxx(nlgeo_bench)
target_link_libraries(nlgeo_bench PUBLIC nlgeo_app PRIVATE nlgeo_warnings nlohmann_json::nlohmann_json TBB::tbb)
