// The PETSc module (internal to nonlocal/). With shared libraries the code that includes PETSc
// (BoomerAMG, nonlocal/petsc/amg_petsc.cpp; the MPI runs' KSP, nonlocal/petsc/mpi_petsc.cpp) is the module
// libnlgeo_petsc.so next to libnlgeo_nonlocal, loaded on first use, so that programs which never
// ask for it do not load PETSc, MPI and their ~90 libraries at start-up (about 0.1 s per process);
// with static libraries it is linked in.
#pragma once

#include <string>

namespace nlgeo::detail {

/// The module's entry point `name` (an extern "C" function), or nullptr with `error` saying why
/// and how to fix it (nlgeo built without PETSc, or the module did not load).
void* petsc_entry(const char* name, std::string& error);

}  // namespace nlgeo::detail
