# The nlgeo command: one file per subcommand, CLI11 for the options.
add_executable(nlgeo
  main.cpp
  cmd_check.cpp
  cmd_sdf.cpp
  cmd_bench.cpp
  cmd_verify.cpp
  cmd_solve.cpp
)
target_link_libraries(nlgeo PRIVATE nlgeo_app nlgeo_bench nlgeo_geometry nlgeo_nonlocal nlgeo_warnings CLI11::CLI11
                                    nlohmann_json::nlohmann_json TBB::tbb)
nlgeo_cxx(nlgeo)
if(TARGET nlgeo_petsc)  # loaded at run time by problem.preconditioner = "amg"
  add_dependencies(nlgeo nlgeo_petsc)
endif()
# build/apps/nlgeo, where the documentation and scripts/ look for it.
set_target_properties(nlgeo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/apps)
