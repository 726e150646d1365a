#include <cstring>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/amg_preconditioner.hpp>
#include <nlgeo/nonlocal/petsc/amg_backend.hpp>
#include <nlgeo/nonlocal/petsc/petsc_module.hpp>

namespace nlgeo {

namespace {

using Create = detail::AmgBackend* (*)(const System&, double, double, const std::vector<double>&, bool);

/// The backend's constructor, or why there is none.
struct Factory {
  Create create = nullptr;
  std::string error;
};

const Factory& factory() {
  static const Factory f = [] {
    Factory out;
    void* entry = detail::petsc_entry("nlgeo_amg_create", out.error);
    if (entry != nullptr)
      std::memcpy(&out.create, &entry, sizeof out.create);  // dlsym's object pointer to a function pointer
    else
      out.error = "the amg preconditioners (hypre BoomerAMG) are not available: " + out.error + "; or use preconditioner = \"multigrid\"";
    return out;
  }();
  return f;
}

}  // namespace

bool amg_available() { return factory().create != nullptr; }

struct AmgPreconditioner::Impl {
  std::unique_ptr<detail::AmgBackend> backend;
};

AmgPreconditioner::AmgPreconditioner(const System& system, double sigma, double tau, const std::vector<double>& diag, AmgMatrix which)
    : impl_(std::make_unique<Impl>()) {
  const Factory& f = factory();
  if (f.create == nullptr) throw ParameterError(f.error);
  impl_->backend.reset(f.create(system, sigma, tau, diag, which == AmgMatrix::surrogate));
}

AmgPreconditioner::~AmgPreconditioner() = default;

void AmgPreconditioner::apply(const std::vector<double>& r, std::vector<double>& z) const { impl_->backend->apply(r, z); }

std::int64_t AmgPreconditioner::matrix_nonzeros() const { return impl_->backend->nonzeros(); }

std::string AmgPreconditioner::type() const { return impl_->backend->type(); }

}  // namespace nlgeo
