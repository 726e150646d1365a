#include "nonlocal/amg_preconditioner.hpp"

#include <cstring>

#include "geometry/errors.hpp"
#include "nonlocal/amg_backend.hpp"

#ifdef NLGEO_AMG_MODULE
#include <dlfcn.h>

#include <filesystem>
#endif

namespace nlgeo {

namespace {

using Create = detail::AmgBackend* (*)(const System&, double, double, const std::vector<double>&, bool);

/// The backend's constructor, or why there is none.
struct Factory {
  Create create = nullptr;
  std::string error;
};

[[maybe_unused]] const std::string kRebuild =
    "install Debian's libpetsc-real-dev and reconfigure with -DNLGEO_WITH_PETSC=ON (on by default when pkg-config finds PETSc), "
    "or use preconditioner = \"multigrid\"";

#ifdef NLGEO_AMG_MODULE
/// Any object of this library: dladdr finds the library's file by it.
const char kAnchor = 0;

/// The module next to this library (the build tree and the install prefix keep them together),
/// loaded globally: Open MPI loads plugins of its own that look for its symbols there.
Factory load_module() {
  Factory out;
  std::filesystem::path path = NLGEO_AMG_MODULE;
  Dl_info info{};
  if (dladdr(&kAnchor, &info) != 0 && info.dli_fname != nullptr) path = std::filesystem::path(info.dli_fname).parent_path() / path;
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL);
  void* symbol = handle != nullptr ? dlsym(handle, "nlgeo_amg_create") : nullptr;
  if (symbol == nullptr) {
    const char* why = dlerror();
    out.error = "the amg preconditioners could not load their PETSc module " + path.string() + " (" + (why != nullptr ? why : "?") + "); " +
                kRebuild;
    return out;
  }
  std::memcpy(&out.create, &symbol, sizeof out.create);  // dlsym's object pointer to a function pointer
  return out;
}
#endif

const Factory& factory() {
  static const Factory f = [] {
#if defined(NLGEO_AMG_MODULE)
    return load_module();
#elif defined(NLGEO_HAVE_PETSC)
    return Factory{&nlgeo_amg_create, {}};
#else
    return Factory{nullptr, "the amg preconditioners (hypre BoomerAMG) need nlgeo built with PETSc: " + kRebuild};
#endif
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
