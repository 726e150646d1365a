// The seam between AmgPreconditioner (in nlgeo_nonlocal) and its PETSc implementation (internal
// to nonlocal/). With shared libraries the implementation is the module libnlgeo_petsc.so, loaded
// on first use, so that programs which never ask for AMG do not load PETSc, MPI and their ~90
// libraries at start-up (about 0.1 s per process); with static libraries it is linked in.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo::detail {

/// BoomerAMG set up on one matrix (nonlocal/amg_preconditioner.hpp says which and how).
class AmgBackend {
 public:
  virtual ~AmgBackend() = default;
  virtual void apply(const std::vector<double>& r, std::vector<double>& z) const = 0;
  virtual std::int64_t nonzeros() const = 0;
  virtual std::string type() const = 0;
};

}  // namespace nlgeo::detail

/// The module's one entry point: a new backend (`surrogate`: the 7-point matrix, else the full
/// one), owned by the caller. Throws the nlgeo errors of AmgPreconditioner's constructor.
extern "C" nlgeo::detail::AmgBackend* nlgeo_amg_create(const nlgeo::System& system, double sigma, double tau,
                                                       const std::vector<double>& diag, bool surrogate);
