# The command's pieces that tests and the Python module use directly (expressions, scenes, the
# planner, the sdf and solve jobs); the nlgeo executable links them. Included as
# "apps/common/...", from the project root.
add_library(nlgeo_app STATIC
  expression.cpp
  scene.cpp
  planner.cpp
  terminal_progress.cpp
  solve_job.cpp
  output_staging.cpp
  scene_data.cpp
  grid_fields.cpp
  json_report.cpp
  geometry_warnings.cpp
  domain_checks.cpp
  sdf_job.cpp
  resource_paths.cpp
)
nlgeo_cxx(nlgeo_app)
# Position-independent so that the Python module (a shared object) can link it.
set_target_properties(nlgeo_app PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(nlgeo_app PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_app PUBLIC nlgeo_geometry nlgeo_nonlocal nlohmann_json::nlohmann_json
                                PRIVATE nlgeo_warnings muparser::muparser tomlplusplus::tomlplusplus TBB::tbb)
# Installed, the bundled data and scripts sit in PREFIX/share/nlgeo, found from the binary's own
# location; the build tree's binary falls back to the source tree.
file(RELATIVE_PATH nlgeo_bin_to_share "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_DATADIR}/nlgeo")
set_source_files_properties(resource_paths.cpp PROPERTIES COMPILE_DEFINITIONS
  "NLGEO_BIN_TO_SHARE=\"${nlgeo_bin_to_share}\";NLGEO_SOURCE_DATA_DIR=\"${PROJECT_SOURCE_DIR}/data\";NLGEO_SOURCE_SCRIPTS_DIR=\"${PROJECT_SOURCE_DIR}/scripts\"")
