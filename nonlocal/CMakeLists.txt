# Nonlocal diffusion: kernels, stencils, point sets and operators so far; formulations and solvers
# follow (issue 3).
add_library(nlgeo_nonlocal
  kernels.cpp
  stencil.cpp
  stencil_operator.cpp
)
target_include_directories(nlgeo_nonlocal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry nlgeo_warnings Eigen3::Eigen PRIVATE TBB::tbb)
