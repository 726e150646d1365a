# Nonlocal diffusion: kernels, point sets, operators, solvers (issue 3). For now the kernels.
add_library(nlgeo_nonlocal
  kernels.cpp
  stencil.cpp
)
target_include_directories(nlgeo_nonlocal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry nlgeo_warnings)
