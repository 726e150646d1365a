# Nonlocal diffusion: kernels, stencils, operators, formulations, solvers and verification studies.
add_library(nlgeo_nonlocal
  kernels.cpp
  stencil.cpp
  stencil_operator.cpp
  bandwidth_probe.cpp
  problem.cpp
  system_builder.cpp
  consistent_layer.cpp
  solver.cpp
  multigrid.cpp
  amg_preconditioner.cpp
  verification.cpp
)
nlgeo_library(nlgeo_nonlocal nonlocal HEADERS
  amg_preconditioner.hpp
  bandwidth_probe.hpp
  collective.hpp
  consistent_layer.hpp
  distributed.hpp
  kernels.hpp
  multigrid.hpp
  problem.hpp
  solver.hpp
  stencil.hpp
  stencil_operator.hpp
  system_builder.hpp
  verification.hpp
)
# Eigen is public: stencil_operator.hpp returns an Eigen sparse matrix.
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry Eigen3::Eigen PRIVATE TBB::tbb)
# PETSc only inside amg_petsc.cpp (BoomerAMG) and mpi_petsc.cpp (the MPI runs' KSP). With shared
# libraries they are the module libnlgeo_petsc.so, loaded on first use (nonlocal/petsc/petsc_module.hpp),
# so that no other program loads PETSc and MPI; without PETSc both throw the fix.
target_sources(nlgeo_nonlocal PRIVATE petsc/petsc_module.cpp distributed.cpp)
if(NLGEO_WITH_PETSC)
  target_compile_definitions(nlgeo_nonlocal PRIVATE NLGEO_HAVE_PETSC)
  if(NLGEO_SHARED_LIBS)
    add_library(nlgeo_petsc MODULE petsc/amg_petsc.cpp petsc/mpi_petsc.cpp)
    nlgeo_cxx(nlgeo_petsc)
    target_link_libraries(nlgeo_petsc PRIVATE nlgeo_nonlocal nlgeo_warnings PkgConfig::PETSC PkgConfig::PETSC_MPI TBB::tbb)
    target_compile_definitions(nlgeo_nonlocal PRIVATE NLGEO_PETSC_MODULE="$<TARGET_FILE_NAME:nlgeo_petsc>")
    target_link_libraries(nlgeo_nonlocal PRIVATE ${CMAKE_DL_LIBS})
    install(TARGETS nlgeo_petsc LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  else()
    target_sources(nlgeo_nonlocal PRIVATE petsc/amg_petsc.cpp petsc/mpi_petsc.cpp)
    target_link_libraries(nlgeo_nonlocal PRIVATE $<BUILD_INTERFACE:PkgConfig::PETSC> $<BUILD_INTERFACE:PkgConfig::PETSC_MPI>)
  endif()
endif()
